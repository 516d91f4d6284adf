"""The stable time step of a bonded-disk model, and optional density scaling.

Velocity Verlet (what ``fix nve/bpm/sphere`` integrates) is stable for a linear
system when ``dt < 2 / omega_max``, omega_max the highest natural frequency. This
module builds the linearised stiffness of the model -- every bond (normal Kr, shear
Ks with its rotational coupling, bending Kb) and every touching pair (contact kn,
kt), each disk with 3 degrees of freedom (x, y, rotation about z), disks of the
plates held fixed -- and finds omega_max of ``M^-1/2 K M^-1/2`` with Lanczos
(:func:`scipy.sparse.linalg.eigsh`); masses are the disks' (``rho pi r^2 t``) and
moments of inertia those of disks (``m r^2 / 2``, what ``fix nve/bpm/sphere disc``
uses). A pair that is bonded counts with the stiffer of its bond and its contact
spring, so the step stays stable after the bond breaks and the contact takes over.

Figures reported (:class:`TimestepReport`):

- ``dt_critical_s``: the stable step with the bond and contact dashpots, the limit
  (-beta + sqrt(beta^2 + 4 omega^2)) / omega^2 of velocity Verlet with damping forces
  taken from the half-step velocities (what LAMMPS does), with omega_max and the
  largest damping rate beta_max (largest eigenvalue of M^-1/2 C M^-1/2); for models
  with rigid bodies, from the highest modes' own (omega_k, beta_k) instead
  (:func:`modal_damped_limit`; docs/speed.md); ``dt_conservative_s`` is the former;
- ``dt_undamped_s`` = 2 / omega_max; ``dt_gershgorin_s``: the same bound with
  Gershgorin's estimates of both eigenvalues (rigorous, ~25 % lower; used when
  Lanczos does not converge);
- ``dt_local_s`` = min over disks of sqrt(m_i / k_i) and sqrt(I_i / k_rot,i), with
  k_i the sum of Kr + Ks over the disk's springs (the PFC-style estimate; it is
  1.3-2 times below 2 / omega_max on hexagonal lattices).

Density scaling (``density_scaling=True``): a stiff aggregate disk has sqrt(m/k) ten
times below a matrix disk, so without scaling the aggregate sets the step for
everyone. Scaling multiplies the mass (and inertia) of every disk whose local
sqrt(m_i/k_i) is below a target tau* by (tau*/tau_i)^2, so that no disk is faster
than tau*; tau* is the largest, over the atom types present, of the median local
time of that type (the matrix's, in an asphalt mixture). Static equilibrium does not
depend on the masses, so a quasi-static test is unchanged as long as it stays
quasi-static: the heavier disks carry larger inertial forces for the same
accelerations, which the run's quasi-static checks (plate force imbalance, kinetic to
stored energy) measure. Scaling a whole phase also lowers the specimen's fundamental
frequency with sqrt(total mass), so the loading must slow down nearly as much as dt
grows: the net gain is bounded by 1 / sqrt(mass fraction of the scaled phase), ~1.4
for the paper's mixtures, and hmadem's runs showed it costs accuracy in tests to
failure (docs/virtual-tests.md). It is off by default.

All quantities SI: m, kg, N/m, s.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from .datafile import PLATE_TYPES, ModelArrays
from .springs import Springs

DEFAULT_SAFETY = 0.7
#: moment of inertia factor fix rigid/small gives a finite-size atom (a sphere's 2/5)
RIGID_ATOM_INERTIA = 0.4


# ----------------------------------------------------------------------------- stiffness
def _touching_pairs(model: ModelArrays, tol: float = 1e-6) -> np.ndarray:
    from scipy.spatial import cKDTree

    if model.n_atoms < 2:
        return np.zeros((0, 2), dtype=np.int64)
    rmax = float(model.radii.max())
    pairs = cKDTree(model.positions).query_pairs(2 * rmax * (1 + tol), output_type="ndarray")
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    d = np.linalg.norm(model.positions[pairs[:, 0]] - model.positions[pairs[:, 1]], axis=1)
    keep = d <= (model.radii[pairs[:, 0]] + model.radii[pairs[:, 1]]) * (1 + tol)
    pairs = np.sort(pairs[keep], axis=1)
    return pairs


def spring_list(model: ModelArrays, springs: Springs, *,
                static: bool = False) -> dict[str, np.ndarray]:
    """Every spring and dashpot of the linearised model: pair indices (i, j); stiffness
    kn, ks (N/m), kb (N m/rad); damping cn, cs (N s/m), cb (N m s). Bonded pairs take
    the larger of bond and contact value per component (after a break the contact
    takes over: the right choice for the stability limit).

    ``static=True`` gives the springs of the intact model instead: bonded pairs use the
    bond only (LAMMPS switches the contact off between bonded disks), and contacts
    with mu = 0 have no tangential spring (their tangential force is capped at 0)."""
    springs.check()
    bonds = np.sort(np.asarray(model.bonds, dtype=np.int64).reshape(-1, 2), axis=1)
    nb = len(bonds)
    vals = {k: np.zeros(nb) for k in ("kn", "ks", "kb", "cn", "cs", "cb")}
    ri, rj = model.radii[bonds[:, 0]], model.radii[bonds[:, 1]]
    for t in np.unique(model.bond_types):
        if int(t) not in springs.bond:
            raise InputError(f"bond type {int(t)} has no bond_coeff")
        sel = model.bond_types == t
        per_bond = springs.bond_springs(int(t), ri[sel], rj[sel])
        for key in ("kn", "ks", "kb", "cn", "cs", "cb"):
            vals[key][sel] = per_bond[key]
    contacts = _touching_pairs(model)
    ti, tj = model.types[contacts[:, 0]], model.types[contacts[:, 1]]
    mi, mj = model.masses[contacts[:, 0]], model.masses[contacts[:, 1]]
    m_eff = mi * mj / (mi + mj)
    ck = {k: np.zeros(len(contacts)) for k in ("kn", "ks", "cn", "cs")}
    for a, b in {(int(min(x, y)), int(max(x, y))) for x, y in zip(ti, tj)}:
        sel = (np.minimum(ti, tj) == a) & (np.maximum(ti, tj) == b)
        ck["kn"][sel], ck["ks"][sel] = springs.pair_springs(a, b)
        ck["cn"][sel], ck["cs"][sel] = springs.pair_damping(a, b, m_eff[sel])
        if static and springs.pair.get((a, b), {}).get("mu") == 0.0:
            ck["ks"][sel] = 0.0
    n = model.n_atoms
    pos = {int(k): m for m, k in enumerate(bonds[:, 0] * n + bonds[:, 1])}
    extra = []
    for m, k in enumerate(contacts[:, 0] * n + contacts[:, 1]):
        idx = pos.get(int(k))
        if idx is None:
            extra.append(m)
        elif not static:
            for key in ("kn", "ks", "cn", "cs"):
                vals[key][idx] = max(vals[key][idx], ck[key][m])
    extra = np.asarray(extra, dtype=np.int64)
    out = {"pairs": np.vstack([bonds, contacts[extra]]) if len(extra) else bonds}
    for key in ("kn", "ks", "kb", "cn", "cs", "cb"):
        add = ck[key][extra] if key in ck else np.zeros(len(extra))
        out[key] = np.concatenate([vals[key], add]) if len(extra) else vals[key]
    return out


def _assemble(model: ModelArrays, s: dict[str, np.ndarray], kn: str, ks: str, kb: str):
    import scipy.sparse as sp

    p = s["pairs"]
    a, b = p[:, 0], p[:, 1]
    d = model.positions[a] - model.positions[b]
    length = np.linalg.norm(d, axis=1)
    if np.any(length <= 0):
        raise InputError("stiffness_matrix(): two disks sit at the same position")
    nx, ny = d[:, 0] / length, d[:, 1] / length
    ra, rb = model.radii[a], model.radii[b]
    # generalised strain vectors over (ux_a, uy_a, th_a, ux_b, uy_b, th_b)
    z = np.zeros_like(nx)
    g_n = np.stack([nx, ny, z, -nx, -ny, z], axis=1)
    g_s = np.stack([-ny, nx, -ra, ny, -nx, -rb], axis=1)
    g_b = np.stack([z, z, np.ones_like(z), z, z, -np.ones_like(z)], axis=1)
    k_loc = (s[kn][:, None, None] * g_n[:, :, None] * g_n[:, None, :]
             + s[ks][:, None, None] * g_s[:, :, None] * g_s[:, None, :]
             + s[kb][:, None, None] * g_b[:, :, None] * g_b[:, None, :])
    idx = np.stack([3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2], axis=1)
    rows = np.repeat(idx[:, :, None], 6, axis=2).ravel()
    cols = np.repeat(idx[:, None, :], 6, axis=1).ravel()
    n3 = 3 * model.n_atoms
    return sp.csr_matrix((k_loc.ravel(), (rows, cols)), shape=(n3, n3))


def damping_matrix(model: ModelArrays, springs: Springs | dict[str, np.ndarray]):
    """The (3N, 3N) sparse damping matrix of the bond and contact dashpots (N s/m)."""
    s = springs if isinstance(springs, dict) else spring_list(model, springs)
    return _assemble(model, s, "cn", "cs", "cb")


def stiffness_matrix(model: ModelArrays, springs: Springs | dict[str, np.ndarray]):
    """The (3N, 3N) sparse stiffness of the linearised model at its reference state
    (DOFs x, y, theta of every disk; plates included, remove them to hold them fixed)."""
    s = springs if isinstance(springs, dict) else spring_list(model, springs)
    return _assemble(model, s, "kn", "ks", "kb")


# ----------------------------------------------------------------------------- time step
@dataclass(frozen=True)
class TimestepReport:
    """The time step and how it was found (SI)."""

    dt_s: float  #: the step to use: safety * dt_critical_s
    dt_critical_s: float  #: 2 / omega_max of the linearised model (with the masses used)
    dt_local_s: float  #: min over disks of sqrt(m/k) and sqrt(I/k_rot)
    dt_gershgorin_s: float  #: rigorous lower bound on dt_critical_s
    safety: float
    method: str  #: "lanczos" or "gershgorin"
    omega_max_rad_s: float
    density_scaling: bool
    mass_factors: np.ndarray = field(repr=False)  #: per-atom mass multipliers (1 = unscaled)
    tau_target_s: float | None = None
    dt_critical_unscaled_s: float | None = None
    #: estimated P-wave speed of the slowest phase, m/s: 0.8 R / tau, tau the largest
    #: per-type median of sqrt(m/k) (exact to ~1 % for a hexagonal lattice, Ks = Kr/3)
    wave_speed_m_s: float | None = None
    dt_undamped_s: float | None = None  #: 2 / omega_max (no dashpots)
    damping_rate_max_s: float | None = None  #: largest eigenvalue of M^-1/2 C M^-1/2, 1/s
    #: the damped limit pairing omega_max with beta_max (dt_critical_s before modal)
    dt_conservative_s: float | None = None
    zeta_top_mode: float | None = None  #: damping ratio of the highest mode (modal analysis)

    def to_dict(self) -> dict[str, Any]:
        f = self.mass_factors
        return {
            "dt_s": self.dt_s,
            "dt_critical_s": self.dt_critical_s,
            "dt_local_s": self.dt_local_s,
            "dt_gershgorin_s": self.dt_gershgorin_s,
            "safety": self.safety,
            "method": self.method,
            "omega_max_rad_s": self.omega_max_rad_s,
            "density_scaling": self.density_scaling,
            "tau_target_s": self.tau_target_s,
            "dt_critical_unscaled_s": self.dt_critical_unscaled_s,
            "wave_speed_m_s": self.wave_speed_m_s,
            "dt_undamped_s": self.dt_undamped_s,
            "damping_rate_max_s": self.damping_rate_max_s,
            "dt_conservative_s": self.dt_conservative_s,
            "zeta_top_mode": self.zeta_top_mode,
            "mass_factor_max": float(f.max()) if len(f) else 1.0,
            "mass_factor_mean": float(f.mean()) if len(f) else 1.0,
            "scaled_fraction": float(np.mean(f > 1.0 + 1e-12)) if len(f) else 0.0,
        }


def _local_times(model: ModelArrays, s: dict[str, np.ndarray], masses: np.ndarray):
    n = model.n_atoms
    p = s["pairs"]
    k_tr = np.zeros(n)
    k_rot = np.zeros(n)
    for col, r in ((0, model.radii[p[:, 0]]), (1, model.radii[p[:, 1]])):
        np.add.at(k_tr, p[:, col], s["kn"] + s["ks"])
        np.add.at(k_rot, p[:, col], s["ks"] * r * r + s["kb"])
    inertia = 0.5 * masses * model.radii ** 2
    with np.errstate(divide="ignore"):
        tau = np.where(k_tr > 0, np.sqrt(masses / np.where(k_tr > 0, k_tr, 1.0)), np.inf)
        tau_r = np.where(k_rot > 0, np.sqrt(inertia / np.where(k_rot > 0, k_rot, 1.0)), np.inf)
    return tau, tau_r


def rigid_reduction(model: ModelArrays, masses: np.ndarray):
    """For a model with rigid bodies: the (3N, n_red) sparse map T from the reduced
    DOFs to every disk's (x, y, theta), and the reduced diagonal mass (n_red,).

    Reduced DOFs: (x, y, theta) of every free mobile disk, and (x_cm, y_cm, theta) of
    every body about its centre of mass, where a disk at offset (dx, dy) from it moves
    by (U - theta dy, V + theta dx) and turns by theta. About the centre of mass the
    body's mass matrix is diagonal: M, M and I = sum(m_i (dx^2 + dy^2) + 0.4 m_i r_i^2)
    (fix rigid/small's inertia of a finite-size atom). Plates are left out (fixed)."""
    import scipy.sparse as sp

    bodies = model.bodies if model.bodies is not None else np.zeros(model.n_atoms, np.int64)
    mob = model.mobile
    free = np.flatnonzero(mob & (bodies == 0))
    nb = int(bodies.max()) if len(bodies) else 0
    rows, cols, vals = [], [], []
    nf = len(free)
    for k in range(3):
        rows.append(3 * free + k)
        cols.append(3 * np.arange(nf) + k)
        vals.append(np.ones(nf))
    inertia_free = 0.5 * masses[free] * model.radii[free] ** 2
    mred = [np.stack([masses[free], masses[free], inertia_free], axis=1).ravel()]
    if nb:
        sel = np.flatnonzero(bodies > 0)
        k = bodies[sel] - 1
        m = masses[sel]
        mb = np.bincount(k, m, nb)
        cx = np.bincount(k, m * model.positions[sel, 0], nb) / mb
        cy = np.bincount(k, m * model.positions[sel, 1], nb) / mb
        dx, dy = model.positions[sel, 0] - cx[k], model.positions[sel, 1] - cy[k]
        ib = np.bincount(k, m * (dx * dx + dy * dy) + RIGID_ATOM_INERTIA * m * model.radii[sel] ** 2, nb)
        base = 3 * nf + 3 * k
        one = np.ones(len(sel))
        rows += [3 * sel, 3 * sel, 3 * sel + 1, 3 * sel + 1, 3 * sel + 2]
        cols += [base, base + 2, base + 1, base + 2, base + 2]
        vals += [one, -dy, one, dx, one]
        mred.append(np.stack([mb, mb, ib], axis=1).ravel())
    n_red = 3 * (nf + nb)
    T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * model.n_atoms, n_red))
    return T, np.concatenate(mred)


def _reduced(model: ModelArrays, X, masses: np.ndarray):
    """M^-1/2 X M^-1/2 over the mobile DOFs (plates held fixed; rigid bodies by their
    own 3 DOFs, :func:`rigid_reduction`), CSR."""
    import scipy.sparse as sp

    mob = np.flatnonzero(model.mobile)
    if len(mob) == 0:
        raise InputError("critical_timestep(): the model has no mobile disk")
    if model.bodies is not None and np.any(model.bodies > 0):
        T, mred = rigid_reduction(model, masses)
        Xm = (T.T @ X @ T).tocsr()
        minv = 1.0 / mred
    else:
        dof = np.stack([3 * mob, 3 * mob + 1, 3 * mob + 2], axis=1).ravel()
        Xm = X[dof][:, dof]
        inertia = 0.5 * masses[mob] * model.radii[mob] ** 2
        minv = np.stack([1 / masses[mob], 1 / masses[mob], 1 / inertia], axis=1).ravel()
    d = sp.diags(np.sqrt(minv))
    return (d @ Xm @ d).tocsr()


#: highest modes whose own damping rates set the modal damped step
N_MODES = 16


def modal_damped_limit(model: ModelArrays, K, C, masses: np.ndarray, beta_max: float,
                       n_modes: int = N_MODES) -> tuple[float, float]:
    """The damped stable step from the modes themselves: for the ``n_modes`` highest
    modes of M^-1/2 K M^-1/2 (omega_k, eigenvector v_k), their damping rate
    beta_k = v_k' M^-1/2 C M^-1/2 v_k, and the step min_k of the damped limit of
    (omega_k, beta_k); every lower mode is bounded by (omega_n, beta_max). Returns the
    step (s) and the damping ratio beta / (2 omega) of the highest mode. Exact for
    damping that the modes diagonalise, a close estimate for light damping (zeta ~ 0.1)
    otherwise; the conservative pairing of omega_max with beta_max it replaces cut
    the step 1.7x on bonded-aggregate models whose top modes (aggregate spins) have
    zeta ~ 0.5 (docs/speed.md)."""
    import scipy.sparse.linalg as spl

    A = _reduced(model, K, masses)
    n = A.shape[0]
    if n <= n_modes + 2:
        lam, V = np.linalg.eigh(A.toarray())
    else:
        v0 = np.cos(np.arange(n) * 0.7) + 1.5
        lam, V = spl.eigsh(A, k=n_modes, which="LA", tol=1e-6, v0=v0, maxiter=20000)
    B = _reduced(model, C, masses)
    beta = np.einsum("ij,ij->j", V, B @ V)
    lam = np.maximum(lam, 0.0)
    w = np.sqrt(lam)
    top = int(np.argmax(w))
    limits = [_damped_limit(float(a), float(b)) for a, b in zip(w, beta)]
    if n > n_modes + 2:
        limits.append(_damped_limit(float(w.min()), beta_max))
    zeta_top = float(beta[top] / (2.0 * w[top])) if w[top] > 0 else 0.0
    return float(min(limits)), zeta_top


def _lam_max(model: ModelArrays, X, masses: np.ndarray,
             tol: float = 1e-4) -> tuple[float, float, str]:
    """Largest eigenvalue of M^-1/2 X M^-1/2 over the mobile DOFs (plates held fixed;
    rigid bodies by their own 3 DOFs, :func:`rigid_reduction`), its Gershgorin bound,
    and the method ("lanczos", "dense" or "gershgorin")."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    A = _reduced(model, X, masses)
    gersh = float(np.max(np.asarray(abs(A).sum(axis=1)).ravel())) if A.nnz else 0.0
    if A.nnz == 0:
        return 0.0, 0.0, "dense"
    if A.shape[0] <= 30:
        lam = float(np.max(np.linalg.eigvalsh(A.toarray())))
        return max(lam, 0.0), gersh, "dense"
    try:
        # a fixed start vector keeps the result identical on every MPI rank
        v0 = np.cos(np.arange(A.shape[0]) * 0.7) + 1.5
        lam = float(spl.eigsh(A, k=1, which="LA", tol=tol, maxiter=5000, v0=v0,
                              return_eigenvectors=False)[0])
        if not (math.isfinite(lam) and lam >= 0):
            raise ValueError(lam)
        return lam, gersh, "lanczos"
    except Exception:  # ArpackNoConvergence or a degenerate matrix: use the rigorous bound
        return gersh, gersh, "gershgorin"


def _damped_limit(omega: float, beta: float) -> float:
    """Largest stable dt of leapfrog / velocity Verlet with lagged velocity damping for
    an oscillator of frequency omega (rad/s) and damping rate beta = c/m (1/s):
    4 - (omega dt)^2 - 2 beta dt > 0."""
    if omega <= 0:
        return math.inf
    return (-beta + math.sqrt(beta * beta + 4.0 * omega * omega)) / (omega * omega)


def mass_scaling_factors(model: ModelArrays, springs: Springs | dict[str, np.ndarray],
                         tau_target: float | None = None,
                         max_factor: float = math.inf) -> tuple[np.ndarray, float]:
    """Per-atom mass factors >= 1 that lift every mobile disk's local time sqrt(m/k) to
    at least ``tau_target`` (s; default: the largest per-type median local time), and
    the target used; no factor exceeds ``max_factor``. Plates keep factor 1."""
    s = springs if isinstance(springs, dict) else spring_list(model, springs)
    tau, _ = _local_times(model, s, model.masses)
    mob = model.mobile & np.isfinite(tau)
    if tau_target is None:
        meds = [float(np.median(tau[mob & (model.types == t)]))
                for t in np.unique(model.types[mob])]
        tau_target = max(meds) if meds else 0.0
    if not (math.isfinite(tau_target) and tau_target >= 0):
        raise InputError(f"mass_scaling_factors(): tau_target must be >= 0 s, got {tau_target!r}")
    f = np.ones(model.n_atoms)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = mob & (tau < tau_target)
        f[need] = np.minimum((tau_target / tau[need]) ** 2, max_factor)
    return f, float(tau_target)


def critical_timestep(model: ModelArrays, springs: Springs, *, safety: float = DEFAULT_SAFETY,
                      density_scaling: bool = False, tau_target: float | None = None,
                      max_factor: float = math.inf, modal: bool | None = None) -> TimestepReport:
    """The stable step of ``model`` with ``springs`` (see the module docstring).

    ``modal``: the damped limit from the highest modes' own damping rates
    (:func:`modal_damped_limit`) instead of the pairing of omega_max with beta_max
    (kept as ``dt_conservative_s``). None (default): modal for models with rigid
    aggregate bodies, where it gains ~3 %; bonded models keep the step they had
    (their top modes are heavily damped: the two agree on hmadem's sections, and
    other tests compare runs at that step to 1e-6).

    dt_critical_s accounts for the dashpots: with omega_max the highest frequency and
    beta_max the largest damping rate (largest eigenvalue of M^-1/2 C M^-1/2, taken
    together as if one mode had both: conservative), velocity Verlet with the damping
    forces of LAMMPS (computed from the half-step velocities) is stable for
    dt < (-beta + sqrt(beta^2 + 4 omega^2)) / omega^2 (2 / omega without damping).

    Raises InputError for impossible parameters: non-positive stiffness or mass, a
    safety factor outside (0, 1].
    """
    from dataclasses import replace as _replace

    if not (isinstance(safety, (int, float)) and math.isfinite(safety) and 0 < safety <= 1):
        raise InputError(f"critical_timestep(): safety must be in (0, 1], got {safety!r}")
    s = spring_list(model, springs)
    K = stiffness_matrix(model, s)
    _, tau_slow = mass_scaling_factors(model, s, None)
    mob0 = model.mobile
    r_mean = float(np.mean(model.radii[mob0])) if np.any(mob0) else float("nan")
    wave = 0.8 * r_mean / tau_slow if tau_slow > 0 else None
    factors = np.ones(model.n_atoms)
    target = None
    dt_unscaled = None
    if density_scaling:
        lam0, _, _ = _lam_max(model, K, model.masses)
        beta0, _, _ = _lam_max(model, damping_matrix(model, s), model.masses, tol=1e-2)
        dt_unscaled = _damped_limit(math.sqrt(lam0), beta0)
        if not (max_factor >= 1):
            raise InputError(f"critical_timestep(): max_factor must be >= 1, got {max_factor!r}")
        factors, target = mass_scaling_factors(model, s, tau_target, max_factor)
    masses = model.masses * factors
    scaled = _replace(model, masses=masses)
    # contact damping depends on the masses: rebuild the dashpots if any mass changed
    s_scaled = spring_list(scaled, springs) if np.any(factors != 1.0) else s
    lam, lam_g, method = _lam_max(scaled, K, masses)
    # beta enters dt_crit weakly: 1 % is plenty (and saves half the Lanczos time)
    beta, beta_g, _ = _lam_max(scaled, damping_matrix(scaled, s_scaled), masses, tol=1e-2)
    w = math.sqrt(lam)
    tau, tau_r = _local_times(model, s, masses)
    dt_local = float(min(np.min(tau[mob0]), np.min(tau_r[mob0])))
    dt_conservative = _damped_limit(w, beta)
    dt_crit, zeta_top = dt_conservative, None
    if modal is None:
        modal = model.bodies is not None and bool(np.any(model.bodies > 0))
    if modal and beta > 0 and method != "gershgorin":
        try:
            dt_modal, zeta_top = modal_damped_limit(scaled, K, damping_matrix(scaled, s_scaled),
                                                    masses, beta)
            # never above the undamped limit, never below the conservative one
            dt_crit = min(max(dt_modal, dt_conservative), 2.0 / w)
        except Exception:  # ArpackNoConvergence: keep the conservative pairing
            zeta_top = None
    return TimestepReport(
        dt_s=safety * dt_crit, dt_critical_s=dt_crit, dt_local_s=dt_local,
        dt_gershgorin_s=_damped_limit(math.sqrt(lam_g), beta_g), safety=float(safety),
        method=method, omega_max_rad_s=w, density_scaling=bool(density_scaling),
        mass_factors=factors, tau_target_s=target, dt_critical_unscaled_s=dt_unscaled,
        wave_speed_m_s=wave, dt_undamped_s=2.0 / w if w > 0 else math.inf,
        damping_rate_max_s=beta, dt_conservative_s=dt_conservative, zeta_top_mode=zeta_top,
    )


def check_timestep(dt: float, report: TimestepReport, *, allow_unstable: bool = False) -> float:
    """Return ``dt`` (s) if it is positive and below the critical step of ``report``;
    raise InputError otherwise (``allow_unstable`` skips the upper bound, for tests
    that provoke a blow-up on purpose)."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
    if dt > report.dt_critical_s and not allow_unstable:
        raise InputError(
            f"dt = {dt:.4g} s is above the stable time step of this model "
            f"(2/omega_max = {report.dt_critical_s:.4g} s); use dt <= "
            f"{report.safety * report.dt_critical_s:.4g} s (safety {report.safety:g}) or leave "
            "dt unset to have it chosen"
        )
    return float(dt)


def write_mass_factors(path: str | os.PathLike, model: ModelArrays, factors: np.ndarray) -> None:
    """An atomfile (``variable NAME atomfile PATH``) of per-atom mass multipliers."""
    from ..io import atomic_file

    with atomic_file(path) as fh:
        fh.write("# hmadem per-atom mass multipliers (density scaling): count, then atom-ID factor\n")
        fh.write(f"{len(model.ids)}\n")
        fh.write("\n".join(f"{int(i)} {float(f):.17g}" for i, f in zip(model.ids, factors)))
        fh.write("\n")


def model_timestep(model_dir: str | os.PathLike, **kw: Any) -> TimestepReport:
    """:func:`critical_timestep` of a model folder (its model.data and coeffs.in, read
    through :class:`hmadem.lmp.folder.ModelFolder`)."""
    from .folder import ModelFolder

    folder = ModelFolder(model_dir)
    return critical_timestep(folder.arrays(), folder.springs(), **kw)


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - thin CLI
    """``python -m hmadem.lmp.timestep MODEL_DIR [--density-scaling] [--safety S]``:
    print the time step for the plain decks (``-var dt``)."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m hmadem.lmp.timestep")
    ap.add_argument("model_dir")
    ap.add_argument("--safety", type=float, default=DEFAULT_SAFETY)
    ap.add_argument("--density-scaling", action="store_true")
    ap.add_argument("--mass-file", help="write the per-atom mass factors (atomfile) here")
    a = ap.parse_args(argv)
    rep = model_timestep(a.model_dir, safety=a.safety, density_scaling=a.density_scaling)
    if a.mass_file:
        from .folder import ModelFolder

        write_mass_factors(a.mass_file, ModelFolder(a.model_dir).arrays(), rep.mass_factors)
    print(json.dumps(rep.to_dict(), indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
