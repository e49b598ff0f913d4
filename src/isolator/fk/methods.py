"""The registry of the forward-kinematics methods: the one list of their names, and the status codes.

Every other place derives from :data:`REGISTRY`: the public API's ``method`` choices and the CLI
(:data:`ALL_METHODS`), the fk_convergence stage (one trace per iterative method, :data:`METHODS`),
the timing study and the benchmark (the methods with a compiled driver, :data:`COMPILED_METHODS`),
and the config schema's ``timing.methods`` (a test checks that its enum equals
:data:`COMPILED_METHODS`). This module imports nothing heavy (no numba, scipy or
sympy), so a Snakemake rule file may read it at parse time.

Conventions are in ``docs/equations.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Method",
    "REGISTRY",
    "METHODS",
    "ALL_METHODS",
    "COMPILED_METHODS",
    "METHOD_CODES",
    "BACKENDS",
    "STATUS_CONVERGED",
    "STATUS_MAX_ITER",
    "STATUS_DIVERGED",
    "STATUS_NONFINITE",
    "STATUS_SINGULAR",
    "STATUS_NAMES",
    "STATUS_MESSAGES",
    "method_info",
]


@dataclass(frozen=True)
class Method:
    """One forward-kinematics method.

    Attributes
    ----------
    name : str
        The ``method`` argument of :func:`isolator.fk.reference.forward_kinematics`.
    update : str
        Its update rule in :mod:`isolator.fk.reference` (the readable specification), or the baseline
        function for ``scipy_*``.
    unknowns : str
        ``"dq"``: the dual quaternion ``x`` (8 unknowns, Eq. 32); ``"euler"``: ``y = (P, alpha, beta,
        gamma)`` of the rotation-matrix model (6 unknowns, Eqs. 17, 46).
    claim : str
        The paper's claim about this method (``""``: ours or a baseline).
    code : int
        Its code in the compiled driver (:mod:`isolator.fk.compiled`); ``-1``: no compiled driver.
    options : tuple of str
        Extra keyword arguments the method accepts.
    paper_iterations : int
        Iterations the paper prints for it (Sec. 4.3-4.4), ``0`` if none.
    paper_time_ms : float
        Time the paper prints for it (Sec. 4.3-4.4), ms, ``0.0`` if none.
    iterative : bool
        An iterative solver from one initial guess (traced by the fk_convergence stage); ``False`` for
        ``all_modes`` (every assembly mode by homotopy continuation, :mod:`isolator.fk.homotopy`).
    """

    name: str
    update: str
    unknowns: str
    claim: str = ""
    code: int = -1
    options: tuple[str, ...] = ()
    paper_iterations: int = 0
    paper_time_ms: float = 0.0
    iterative: bool = True

    @property
    def compiled(self) -> bool:
        """Whether the compiled driver runs this method."""
        return self.code >= 0


#: Name -> method, in the order of the fk_convergence stage's tables.
REGISTRY: dict[str, Method] = {
    m.name: m
    for m in (
        Method("broyden_paper", "BroydenPaper", "dq", "F1", 2, (), 19, 0.004),
        Method("broyden", "Broyden", "dq", "", 1, ("restart_after", "skip_tol")),
        Method("newton_dq", "NewtonDQ", "dq", "F3", 0, (), 10, 0.0156),
        Method("newton_euler", "NewtonEuler", "euler", "F2", 3, (), 7, 0.0312),
        Method("scipy_hybr", "scipy_root", "dq"),
        Method("scipy_lm", "scipy_root", "dq"),
        Method("all_modes", "fk_all_modes", "dq", options=("seed", "cache_dir"), iterative=False),
    )
}

#: Every iterative method name (one initial guess, one answer), in registry order.
METHODS: tuple[str, ...] = tuple(m for m in REGISTRY if REGISTRY[m].iterative)
#: Every ``method`` of :func:`isolator.fk.reference.forward_kinematics` (and the CLI's ``--method``).
ALL_METHODS: tuple[str, ...] = tuple(REGISTRY)
#: The methods of the compiled driver, ordered by their code.
COMPILED_METHODS: tuple[str, ...] = tuple(
    sorted((m for m in METHODS if REGISTRY[m].compiled), key=lambda m: REGISTRY[m].code)
)
#: Name -> code of the compiled driver.
METHOD_CODES: dict[str, int] = {m: REGISTRY[m].code for m in COMPILED_METHODS}
#: Backends of :func:`isolator.fk.reference.forward_kinematics`.
BACKENDS = ("numpy", "numba")

STATUS_CONVERGED = 0  # residual test max|f| <= f_tol passed
STATUS_MAX_ITER = 1  # iteration limit reached
STATUS_DIVERGED = 2  # max|x| exceeded x_max
STATUS_NONFINITE = 3  # the step or the residual became NaN/inf
STATUS_SINGULAR = 4  # the linear solve / inversion failed (exactly singular matrix)
#: Status code -> name (``FKResult.status``, the ``status`` column of the tables).
STATUS_NAMES = ("converged", "max_iter", "diverged", "nonfinite", "singular")
#: Status code -> the message of an :class:`~isolator.fk.reference.FKResult`.
STATUS_MESSAGES = (
    "residual test passed: max|f| <= f_tol",
    "iteration limit reached without passing the residual test",
    "diverged: an iterate left the bound |x_j| <= x_max",
    "the step or the residual became NaN/inf",
    "singular matrix: the linear solve/inversion failed",
)


def method_info(name: str) -> Method:
    """The registry entry of ``name``; a one-line ``ValueError`` listing the methods otherwise."""
    from ..checks import check_choice

    return REGISTRY[check_choice(name, "method", ALL_METHODS)]
