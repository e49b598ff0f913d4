"""Singularity analysis: exact determinant polynomials, loci, sampled surfaces and margins."""
