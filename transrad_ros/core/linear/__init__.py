"""The discretised linear track: stencils, operator, boundaries, Laplace inversion, intervals."""
