"""Independent references: the semi-analytical benchmark (Sect. 4.1) and Newmark stepping."""
