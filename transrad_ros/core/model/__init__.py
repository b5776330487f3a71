"""The case: parameters, the foundation law, the load and the eigenfield (Sects. 2-3)."""
