"""The FK system as eight quadrics in x: derived (Eqs. 25-35), as printed (Eqs. 28-30), exact (sympy)."""
