"""Stepped Euler–Bernoulli cantilever by Hermite-cubic finite elements (PHYSICS.md §3).

The beam is clamped at x = 0 (the stage) and free at x = l. Its properties are piecewise
constant: ``segments`` is a list of (x_start, x_end, EI, rhoA) with EI in N·m² and rhoA in
kg/m, covering [0, l] without gaps. In the piezo span [l1, l2] the caller passes the summed
layers EI = E_b I_b + E_p I_p, rhoA = rho_b A_b + rho_p A_p (PHYSICS.md §3 explains why).

Everything here is plain NumPy/SciPy, run once per scene; the compiled simulator only sees
the modal arrays that ``beam.modal`` derives from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from micro_osc_sim.blas import one_blas_thread

Segment = tuple[float, float, float, float]  # (x_start m, x_end m, EI N·m², rhoA kg/m)


@dataclass(frozen=True)
class BeamMesh:
    """Nodes and per-element properties of a clamped–free beam mesh.

    nodes: (n_el + 1,) node positions, m. ei, rho_a: (n_el,) element EI (N·m²), rhoA (kg/m).
    """

    nodes: np.ndarray
    ei: np.ndarray
    rho_a: np.ndarray

    @property
    def length(self) -> float:
        """Beam length l, m."""
        return float(self.nodes[-1])

    @property
    def n_dof(self) -> int:
        """Free degrees of freedom (w, w') per node, the clamped node removed."""
        return 2 * (len(self.nodes) - 1)


def make_mesh(segments: list[Segment], n_elements: int) -> BeamMesh:
    """Mesh ``segments`` with about ``n_elements`` elements, nodes on every segment boundary.

    Elements are distributed in proportion to segment length (at least 2 per segment), so the
    element size is nearly uniform and the property jumps sit on nodes (no element straddles
    a jump, which would spoil the O(h⁴) convergence).
    """
    length = segments[-1][1]
    nodes = [0.0]
    ei, rho_a = [], []
    for x0, x1, ei_s, rho_s in segments:
        n = max(2, round(n_elements * (x1 - x0) / length))
        pts = np.linspace(x0, x1, n + 1)[1:]
        nodes.extend(pts.tolist())
        ei.extend([ei_s] * n)
        rho_a.extend([rho_s] * n)
    return BeamMesh(np.asarray(nodes), np.asarray(ei), np.asarray(rho_a))


def _element_matrices(h: float, ei: float, rho_a: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite-cubic element stiffness (N/m units per dof pair) and consistent mass (kg)."""
    k = (ei / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )
    m = (rho_a * h / 420.0) * np.array(
        [
            [156.0, 22 * h, 54.0, -13 * h],
            [22 * h, 4 * h * h, 13 * h, -3 * h * h],
            [54.0, 13 * h, 156.0, -22 * h],
            [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
        ]
    )
    return k, m


def assemble(mesh: BeamMesh) -> tuple[np.ndarray, np.ndarray]:
    """Global stiffness K and mass M with the clamp (w = w' = 0 at x = 0) applied."""
    n_full = 2 * len(mesh.nodes)
    k_g = np.zeros((n_full, n_full))
    m_g = np.zeros((n_full, n_full))
    for e in range(len(mesh.ei)):
        h = mesh.nodes[e + 1] - mesh.nodes[e]
        k_e, m_e = _element_matrices(h, mesh.ei[e], mesh.rho_a[e])
        sl = slice(2 * e, 2 * e + 4)
        k_g[sl, sl] += k_e
        m_g[sl, sl] += m_e
    return k_g[2:, 2:], m_g[2:, 2:]


@dataclass(frozen=True)
class BeamModes:
    """Mass-normalised modes of the clamped–free beam.

    omega: (n,) natural angular frequencies, rad/s, ascending.
    vectors: (n_dof, n) nodal (w, w') of each mode, mass-normalised: vᵀ M v = I.
    """

    mesh: BeamMesh
    omega: np.ndarray
    vectors: np.ndarray
    k: np.ndarray
    m: np.ndarray


def solve_modes(mesh: BeamMesh, n_modes: int | None = None) -> BeamModes:
    """Generalized eigenproblem K v = ω² M v; all modes when ``n_modes`` is None."""
    k, m = assemble(mesh)
    n = mesh.n_dof if n_modes is None else min(n_modes, mesh.n_dof)
    # One BLAS thread: a multi-threaded eigen-solve differs in the last bits, and the impact
    # dynamics would amplify that into run-to-run differences between front ends.
    with one_blas_thread():
        w2, vecs = scipy.linalg.eigh(k, m, subset_by_index=[0, n - 1])
    return BeamModes(mesh, np.sqrt(np.maximum(w2, 0.0)), vecs, k, m)


def _locate(mesh: BeamMesh, x: float) -> tuple[int, float, float]:
    """Element index, element length and local coordinate ξ ∈ [0, 1] of position x (m)."""
    nodes = mesh.nodes
    if not (0.0 <= x <= nodes[-1] * (1 + 1e-12)):
        raise ValueError(f"x = {x!r} m is outside the beam [0, {nodes[-1]}] m")
    e = int(np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2))
    h = nodes[e + 1] - nodes[e]
    return e, h, min(max((x - nodes[e]) / h, 0.0), 1.0)


def shape_rows(mesh: BeamMesh, x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows r0, r1, r2 with w(x) = r0·d, w'(x) = r1·d, w''(x) = r2·d for free-dof vector d.

    Hermite cubic shape functions of the element containing x; units follow d (m, rad).
    """
    e, h, s = _locate(mesh, x)
    n_full = 2 * len(mesh.nodes)
    rows = np.zeros((3, n_full))
    n = np.array([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3,
                  h * (-(s**2) + s**3)])
    dn = np.array([-6 * s + 6 * s**2, h * (1 - 4 * s + 3 * s**2), 6 * s - 6 * s**2,
                   h * (-2 * s + 3 * s**2)]) / h
    d2n = np.array([-6 + 12 * s, h * (-4 + 6 * s), 6 - 12 * s, h * (-2 + 6 * s)]) / h**2
    rows[0, 2 * e: 2 * e + 4] = n
    rows[1, 2 * e: 2 * e + 4] = dn
    rows[2, 2 * e: 2 * e + 4] = d2n
    return rows[0, 2:], rows[1, 2:], rows[2, 2:]


def rigid_translation_load(mesh: BeamMesh, m: np.ndarray) -> np.ndarray:
    """Consistent load of a unit base acceleration: M·r with r = (w=1, w'=0) at every node.

    Its modal projection is Γ_n = ∫ ρA φ_n dx (kg·m^½ for mass-normalised φ).
    """
    r = np.zeros(mesh.n_dof)
    r[0::2] = 1.0
    return m @ r


def node_index(mesh: BeamMesh, x: float) -> int:
    """Index of the node at position x (m); raises if no node is there."""
    i = int(np.argmin(np.abs(mesh.nodes - x)))
    if abs(mesh.nodes[i] - x) > 1e-12 * mesh.length:
        raise ValueError(f"no mesh node at x = {x} m")
    return i


def moment_pair_load(mesh: BeamMesh, l1: float, l2: float) -> np.ndarray:
    """Load vector of unit moments −1 at l1 and +1 at l2 (N·m), the piezo's pair (eq. 1).

    Virtual work m·δw'(a) of a concentrated moment gives the modal force M_p[φ'(l2) − φ'(l1)].
    """
    f = np.zeros(mesh.n_dof + 2)
    f[2 * node_index(mesh, l1) + 1] -= 1.0
    f[2 * node_index(mesh, l2) + 1] += 1.0
    return f[2:]
