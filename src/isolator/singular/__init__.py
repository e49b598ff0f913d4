"""Singularity analysis of Sec. 5 (Eqs. 47-50, Figs. 12-13), decided in exact arithmetic.

``exact`` (exact geometries, ``J_x^q`` exact and in floating point, exact determinants), ``locus`` (the locus
polynomials of Eqs. 49-50, certificates, JSON, the compiled grid evaluator), ``surface`` (sampled zero sets),
``margins`` (conditioning at random poses, distances to the singular set). The stage driver is
:mod:`isolator.stages.singularity`; the line Jacobian and THE singular threshold are in :mod:`isolator.kinematics`.
"""
