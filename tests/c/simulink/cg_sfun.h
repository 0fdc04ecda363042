/* The S-functions end by including cg_sfun.h outside MATLAB: nothing to add here. */
