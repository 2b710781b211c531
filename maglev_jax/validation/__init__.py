"""Independent checks: a numpy/scipy reference implementation of the same
equations, closed-form comparisons and the benchmark."""
