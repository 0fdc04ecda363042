/* Reading the numbers of a runtime test's input from stdin (the test drivers of this folder):
 * a malformed input ends the program with exit 2. */
#ifndef CHECK_INPUT_H
#define CHECK_INPUT_H

#include <stdio.h>
#include <stdlib.h>

static inline double read_number(void) {
  double v;
  if (scanf("%lf", &v) != 1) {
    fprintf(stderr, "bad input\n");
    exit(2);
  }
  return v;
}

/* n numbers into x; inline, so that a driver that does not use it gets no warning */
static inline void read_into(double* x, int n) {
  int i;
  for (i = 0; i < n; ++i) x[i] = read_number();
}

#endif /* CHECK_INPUT_H */
