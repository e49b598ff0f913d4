r"""Reachable workspace and orientation capability under the leg stroke (the paper's "further research").

A pose is reachable when its six leg lengths (Eq. 46) lie in the stroke ``[l_min, l_max]`` (Sec. 4.1:
147.1-172.9 mm, ``workspace.leg_range_mm``). Conventions (units, Euler angles of Eq. 17, rotation
vectors) are in ``docs/equations.md``.

Constant-orientation workspace (:func:`position_volume`)
    At a fixed rotation ``R`` leg ``i`` is in its stroke iff ``P`` lies in the spherical shell centred at
    ``c_i = b_i - R a_i`` with radii ``l_min, l_max``: the workspace is the intersection of six shells,
    above the plane of the base joints (``P_z >= max_i b_iz``; the mirror-image assembly below the base
    is excluded). A box is *inside* a shell iff its nearest point is at least ``l_min`` and its farthest
    corner at most ``l_max`` from the centre, *outside* iff its farthest corner is nearer than ``l_min``
    or its nearest point farther than ``l_max``: exact tests, so adaptive cell subdivision gives
    certified bounds ``lower <= volume <= upper`` (inside cells; inside plus undecided cells).
Orientation workspace (:func:`orientation_volume`)
    At a fixed position, rotations by their rotation vector ``phi`` (degrees, ``|phi| <= 180``). Since the
    derivative of the exponential map has norm <= 1, two rotations are at most ``|phi_1 - phi_2|``
    (rad) apart, so leg ``i`` changes by at most ``|a_i| |phi_1 - phi_2|``: a Lipschitz test of a cell from
    its centre, again certified lower/upper bounds (deg^3).
Orientation capability (:func:`orientation_capability`)
    ``psi*``: the largest angle such that every rotation of angle <= ``psi*`` about any axis is reachable.
    Scanned on a Fibonacci sphere of axes and refined by bisection per axis; ``capability_deg`` (the
    minimum over the sampled axes) is an upper bound of ``psi*`` and ``capability_low_deg``, from the
    stroke margins, the scan step and the axes' covering radius (exact, from the spherical Voronoi
    diagram), a certified lower bound.
Singularity-free part (:func:`section_grid`, :func:`regular_component`)
    On a uniform grid of the box of a workspace: the inverse condition number of the scaled line Jacobian
    (:func:`isolator.kinematics.inverse_condition`) and the sign of its determinant. A grid point is
    regular when the inverse condition is at least :data:`isolator.kinematics.SINGULAR_INVERSE_CONDITION`;
    the singularity-free component of the nominal pose is the flood fill (6-neighbours) from it over
    reachable regular points with the determinant's sign of the nominal pose (a sign change between
    neighbours is a crossing of the singular surface). Empty when the nominal pose itself is singular.

Modules: :mod:`.cells` (subdivision, both volumes), :mod:`.capability` (``psi*``), :mod:`.grid` (conditioning
grids, the singularity-free component); every name is importable from :mod:`isolator.reach`.

References
----------
Zheng et al. (2023), Sec. 4.1 (stroke), Sec. 6 and Conclusion 3 (orientation space), Eqs. 17, 20, 46, 47.
"""

from .capability import Capability, covering_radius_deg, fibonacci_axes, orientation_capability
from .cells import (
    KINDS,
    CellVolume,
    box_shell_class,
    check_leg_range,
    orientation_volume,
    position_volume,
    rotations_deg,
    shell_centres,
    subdivide,
)
from .grid import SectionGrid, regular_component, section_grid

__all__ = [
    "KINDS",
    "CellVolume",
    "Capability",
    "SectionGrid",
    "check_leg_range",
    "shell_centres",
    "box_shell_class",
    "subdivide",
    "position_volume",
    "orientation_volume",
    "rotations_deg",
    "fibonacci_axes",
    "covering_radius_deg",
    "orientation_capability",
    "section_grid",
    "regular_component",
]
