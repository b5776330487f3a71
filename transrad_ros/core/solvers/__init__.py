"""Solvers of a passage under one contract (:mod:`.contract`), and the factory that picks one."""
