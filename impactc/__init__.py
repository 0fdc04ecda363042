"""impactc: one YAML problem file in, a nonlinear MPC solver out."""

__version__ = "0.1.0"
