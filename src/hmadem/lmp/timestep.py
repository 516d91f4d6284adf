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
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from .coeffs import BOND_ARGS, PFC_BOND_ARGS  # bond_coeff argument orders (bpm, pfc)

#: atom types of the plates (held fixed in the stability analysis)
PLATE_TYPES = (4, 5)
DEFAULT_SAFETY = 0.7
#: molecule IDs from this one on are rigid aggregate bodies (hmadem.assembly.rigid)
RIGID_MOLECULE0 = 4
#: moment of inertia factor fix rigid/small gives a finite-size atom (a sphere's 2/5)
RIGID_ATOM_INERTIA = 0.4


# ----------------------------------------------------------------------------- model data
@dataclass(frozen=True, eq=False)
class ModelArrays:
    """The parts of a model the time step depends on (SI).

    positions (N, 2) m; radii (N,) m; masses (N,) kg; types (N,) atom types;
    ids (N,) LAMMPS atom IDs; bonds (M, 2) zero-based indices; bond_types (M,).
    """

    positions: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    types: np.ndarray
    ids: np.ndarray
    bonds: np.ndarray
    bond_types: np.ndarray
    #: (N,) rigid body number per disk (0: none; molecule ID - 3 for IDs >= 4), or None
    bodies: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.radii)
        if self.positions.shape != (n, 2) or self.masses.shape != (n,) or self.types.shape != (n,):
            raise InputError("ModelArrays(): positions (N, 2), masses (N,) and types (N,) must "
                             f"match radii ({n},)")
        if n and (np.any(self.masses <= 0) or np.any(self.radii <= 0)
                  or not np.all(np.isfinite(self.masses))):
            raise InputError("ModelArrays(): masses and radii must be positive and finite")

    @property
    def n_atoms(self) -> int:
        return len(self.radii)

    @property
    def mobile(self) -> np.ndarray:
        """Mask of the disks that move under forces (not plates)."""
        return ~np.isin(self.types, PLATE_TYPES)


def read_data_file(path: str | os.PathLike) -> ModelArrays:
    """Read the Atoms and Bonds sections of a bpm/sphere LAMMPS data file.

    Atoms columns: ``id mol type diameter density x y z``; the mass is LAMMPS's,
    ``density * 4/3 pi r^3`` (hmadem's data files store the equivalent sphere density
    so that this is the disk's mass). Independent of LAMMPS (pure text parsing): a
    second reading of the file besides LAMMPS's own, and not MDAnalysis's DATAParser
    because that drops the diameter and density columns the time step needs
    (hmadem.post reads the same file through MDAnalysis for ids, types and bonds).
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"read_data_file(): cannot read {p}: {exc}") from exc
    lines = text.splitlines()
    sections: dict[str, list[str]] = {}
    header = {}
    current = None
    known = {"Atoms", "Bonds", "Velocities", "Masses", "Pair Coeffs", "Bond Coeffs"}
    for raw in lines[1:]:
        line = raw.split("#", 1)[0].strip()
        word = raw.strip().split("#", 1)[0].strip()
        if word in known:
            current = word
            sections[current] = []
            continue
        if not line:
            continue
        if current is None:
            m = re.match(r"^(\d+)\s+(atoms|bonds)$", line)
            if m:
                header[m.group(2)] = int(m.group(1))
            continue
        sections[current].append(line)
    if "Atoms" not in sections:
        raise InputError(f"read_data_file(): {p} has no Atoms section")
    try:
        atoms = np.array([s.split()[:8] for s in sections["Atoms"]], dtype=float)
    except ValueError as exc:
        raise InputError(f"read_data_file(): {p}: Atoms section is not 'id mol type diameter "
                         f"density x y z': {exc}") from exc
    if atoms.ndim != 2 or atoms.shape[1] < 8:
        raise InputError(f"read_data_file(): {p}: Atoms rows need 8 columns (bpm/sphere)")
    order = np.argsort(atoms[:, 0])
    atoms = atoms[order]
    ids = atoms[:, 0].astype(np.int64)
    radii = 0.5 * atoms[:, 3]
    masses = atoms[:, 4] * 4.0 / 3.0 * math.pi * radii ** 3
    index = {int(i): k for k, i in enumerate(ids)}
    bonds = np.zeros((0, 2), dtype=np.int64)
    btypes = np.zeros(0, dtype=np.int64)
    if sections.get("Bonds"):
        b = np.array([s.split()[:4] for s in sections["Bonds"]], dtype=np.int64)
        btypes = b[:, 1]
        lut = np.vectorize(index.__getitem__, otypes=[np.int64])
        try:
            bonds = np.column_stack([lut(b[:, 2]), lut(b[:, 3])])
        except KeyError as exc:
            raise InputError(f"read_data_file(): {p}: a bond names atom {exc} that does not exist") from exc
    if "atoms" in header and header["atoms"] != len(ids):
        raise InputError(f"read_data_file(): {p} declares {header['atoms']} atoms but lists {len(ids)}")
    mol = atoms[:, 1].astype(np.int64)
    bodies = np.where(mol >= RIGID_MOLECULE0, mol - RIGID_MOLECULE0 + 1, 0)
    return ModelArrays(atoms[:, 5:7].copy(), radii, masses, atoms[:, 2].astype(np.int64), ids,
                       bonds, btypes, bodies if np.any(bodies) else None)


# ----------------------------------------------------------------------------- coefficients
@dataclass(frozen=True)
class Springs:
    """Stiffnesses read from a coefficient include file (SI).

    bond: bond type -> dict(kr, ks, kt, kb, ...) (N/m, N m/rad; bpm/rotational) or
    dict(kn, ks, lam, kpn, kps, ...) (hmadem/pfc, ``"bond_model": "pfc"``); pair:
    (i, j) with i <= j -> dict(kn, kt) (N/m). thickness: t, m (the parallel bond's
    section A = 2 R_p t of hmadem/pfc depends on it).
    """

    bond: Mapping[int, Mapping[str, float]]
    pair: Mapping[tuple[int, int], Mapping[str, float]] = field(default_factory=dict)
    thickness: float = 1.0

    def bond_springs(self, bond_type: int, ri: np.ndarray, rj: np.ndarray) -> dict[str, np.ndarray]:
        """Per-bond kn, ks (N/m), kb (N m/rad) and dashpots cn, cs (N s/m), cb (N m s)
        of the bonds of ``bond_type`` between disks of radii ``ri``, ``rj`` (m)."""
        c = self.bond[bond_type]
        one = np.ones(np.shape(ri))
        if c.get("bond_model") == "pfc":
            rp = c["lam"] * np.minimum(ri, rj)
            area, inertia = 2.0 * rp * self.thickness, 2.0 * rp ** 3 * self.thickness / 3.0
            return {"kn": c["kn"] + c["kpn"] * area, "ks": c["ks"] + c["kps"] * area,
                    "kb": c["kpn"] * inertia, "cn": c["gamma_n"] * one,
                    "cs": c["gamma_s"] * one, "cb": c["gamma_r"] * one}
        # bpm/rotational: rolling damping torque 0.5 gamma_r |r| |w1 - w2|, |r| = 2 Rbar
        return {"kn": c["kr"] * one, "ks": c["ks"] * one, "kb": c.get("kb", 0.0) * one,
                "cn": c.get("gamma_n", 0.0) * one, "cs": c.get("gamma_s", 0.0) * one,
                "cb": c.get("gamma_r", 0.0) * 0.5 * (np.asarray(ri) + np.asarray(rj))}

    def pair_springs(self, i: int, j: int) -> tuple[float, float]:
        c = self.pair.get((min(i, j), max(i, j)), {})
        return c.get("kn", 0.0), c.get("kt", 0.0)

    def pair_damping(self, i: int, j: int, m_eff: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normal and tangential damping coefficients (N s/m) of contacts between types
        i and j for effective masses ``m_eff`` (kg), as pair granular computes them."""
        c = self.pair.get((min(i, j), max(i, j)), {})
        model, d0, kn = c.get("damping_model"), c.get("damping", 0.0), c.get("kn", 0.0)
        if model == "coeff_restitution" and 0 < d0 < 1:
            ln_e = math.log(d0)
            zeta = -ln_e / math.sqrt(math.pi ** 2 + ln_e ** 2)
            eta = 2.0 * zeta * np.sqrt(m_eff * kn)
        elif model == "velocity":
            eta = np.full(np.shape(m_eff), d0)
        elif model == "mass_velocity":
            eta = d0 * np.asarray(m_eff)
        else:  # viscoelastic and tsuji scale with the contact area or are not used here
            eta = np.zeros(np.shape(m_eff))
        return eta, c.get("x_gamma_t", 0.0) * eta

    def check(self) -> None:
        """Refuse impossible stiffnesses (InputError)."""
        for t, c in self.bond.items():
            if c.get("bond_model") == "pfc":
                _check_pfc(t, c)
                continue
            for k in ("kr", "ks"):
                v = c.get(k)
                if v is None or not math.isfinite(v) or v <= 0:
                    raise InputError(f"bond type {t}: {k} must be a positive stiffness (N/m), got {v!r}")
            for k in ("kb", "kt"):
                v = c.get(k, 0.0)
                if not math.isfinite(v) or v < 0:
                    raise InputError(f"bond type {t}: {k} must be >= 0 (N m/rad), got {v!r}")
            for k in ("fcr", "fcs", "tct", "tcb"):
                v = c.get(k)
                if v is not None and (not math.isfinite(v) or v <= 0):
                    raise InputError(f"bond type {t}: strength {k} must be positive, got {v!r}")
            for k in ("gamma_n", "gamma_s", "gamma_r", "gamma_t"):
                v = c.get(k, 0.0)
                if not math.isfinite(v) or v < 0:
                    raise InputError(f"bond type {t}: damping {k} must be >= 0, got {v!r}")
        for key, c in self.pair.items():
            for k in ("kn", "kt"):
                v = c.get(k, 0.0)
                if not math.isfinite(v) or v < 0:
                    raise InputError(f"pair {key}: {k} must be >= 0 (N/m), got {v!r}")
            if c.get("kn", 0.0) <= 0:
                raise InputError(f"pair {key}: the contact stiffness kn must be positive, got {c.get('kn')!r}")


def _check_pfc(t: int, c: Mapping[str, float]) -> None:
    for k in ("kn", "ks"):
        if not (math.isfinite(c[k]) and c[k] > 0):
            raise InputError(f"bond type {t}: {k} must be a positive stiffness (N/m), got {c[k]!r}")
    for k in PFC_BOND_ARGS:
        if not math.isfinite(c[k]) or (k in ("mu", "lam", "kpn", "kps") or k.startswith("gamma")) and c[k] < 0:
            raise InputError(f"bond type {t}: {k} must be finite and >= 0, got {c[k]!r}")


def _types(token: str, n: int = 5) -> list[int]:
    if token == "*":
        return list(range(1, n + 1))
    m = re.match(r"^(\d*)\*(\d*)$", token)
    if m:
        lo = int(m.group(1) or 1)
        hi = int(m.group(2) or n)
        return list(range(lo, hi + 1))
    return [int(token)]


def parse_coefficients(text: str, thickness: float = 1.0) -> Springs:
    """Springs from the text of a coefficient include file (``pair_coeff I J hooke kn ...
    tangential linear_history kt ...`` and ``bond_coeff T kr ks kt kb ...`` of
    bpm/rotational, 12 values, or ``bond_coeff T kn ks sn ss mu lam ...`` of
    hmadem/pfc, 13 values); ``thickness`` t, m."""
    bond: dict[int, dict[str, float]] = {}
    pair: dict[tuple[int, int], dict[str, float]] = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].split()
        if not line:
            continue
        if line[0] == "bond_coeff":
            vals = [float(v) for v in line[2:]]
            if len(vals) == len(PFC_BOND_ARGS):
                entry: dict[str, Any] = {"bond_model": "pfc", **dict(zip(PFC_BOND_ARGS, vals))}
            elif 4 <= len(vals) <= len(BOND_ARGS):
                entry = dict(zip(BOND_ARGS, vals))
            else:
                raise InputError(f"bond_coeff line has {len(vals)} values: neither bpm/rotational "
                                 f"({len(BOND_ARGS)}) nor hmadem/pfc ({len(PFC_BOND_ARGS)}): {raw!r}")
            for t in _types(line[1], 3):
                bond[t] = entry
        elif line[0] == "pair_coeff":
            words = line[3:]
            kn = kt = damp0 = 0.0
            x_gamma_t = 0.0
            mu = None
            if words and words[0] in ("hooke", "hertz"):
                kn = float(words[1])
                damp0 = float(words[2])
            if "tangential" in words:
                k = words.index("tangential")
                model = words[k + 1]
                mu = None
                if model in ("linear_history", "mindlin", "mindlin_rescale"):
                    if words[k + 2] != "NULL":
                        kt = float(words[k + 2])
                    x_gamma_t = float(words[k + 3])
                    mu = float(words[k + 4])
                elif model == "linear_nohistory":
                    x_gamma_t = float(words[k + 2])
                    mu = float(words[k + 3])
            dmodel = words[words.index("damping") + 1] if "damping" in words else "viscoelastic"
            for i in _types(line[1]):
                for j in _types(line[2]):
                    pair[(min(i, j), max(i, j))] = {"kn": kn, "kt": kt, "damping_model": dmodel,
                                                    "damping": damp0, "x_gamma_t": x_gamma_t,
                                                    "mu": mu}
    return Springs(bond, pair, float(thickness))


def read_coefficients(path: str | os.PathLike, thickness: float = 1.0) -> Springs:
    """:func:`parse_coefficients` of a file."""
    try:
        return parse_coefficients(Path(path).read_text(), thickness)
    except OSError as exc:
        raise InputError(f"read_coefficients(): cannot read {path}: {exc}") from exc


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
    """:func:`critical_timestep` of ``model_dir/model.data`` with ``model_dir/coeffs.in``."""
    d = Path(model_dir)
    return critical_timestep(read_data_file(d / "model.data"), read_coefficients(d / "coeffs.in"), **kw)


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
        write_mass_factors(a.mass_file, read_data_file(Path(a.model_dir) / "model.data"),
                           rep.mass_factors)
    print(json.dumps(rep.to_dict(), indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
