"""What is computed from solutions: energy, errors, studies."""
