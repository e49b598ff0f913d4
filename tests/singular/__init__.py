"""Tests of isolator.singular (Sec. 5, Eqs. 47-50)."""
