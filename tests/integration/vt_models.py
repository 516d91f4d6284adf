"""Small seeded model folders for the virtual-test tests (built with hmadem's own API)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

R = 0.25e-3  #: disk radius of the test models, m


def _micro(mix, strength: float = 1.0, kinds=("matrix",)):
    from hmadem.micro import MicroOptions, mixture_micro

    micro = mixture_micro(mix, MicroOptions(radius=R))
    if strength != 1.0:
        for kind in kinds:
            ph = getattr(micro, kind)
            micro = dataclasses.replace(
                micro, **{kind: dataclasses.replace(ph, sn=ph.sn * strength, ss=ph.ss * strength)})
    return micro


def lattice_model(out: Path, width: float, height: float, *, strength: float = 1.0,
                  mixture: str = "ac5_neat", orientation: str = "rows", **coeff_options) -> Path:
    """A single-phase matrix lattice (rows along x, or ``orientation="columns"``) with
    plates; ``strength`` multiplies the contact-bond strengths (1e6: elastic, no bond
    breaks)."""
    from hmadem.assembly import single_phase
    from hmadem.lmp.folder import write_model
    from hmadem.lmp.coeffs import CoeffOptions
    from hmadem.materials import load_library

    mix = load_library().mixture(mixture)
    asm = single_phase("matrix", width, height, R, orientation=orientation,
                       density={"aggregate": mix.aggregate.density, "matrix": mix.matrix.density})
    write_model(out, asm, _micro(mix, strength), {"test": "lattice"}, mixture=mix,
                coeff_options=CoeffOptions(**coeff_options), figure=False)
    return out


def hma_model(out: Path, width_mm: float = 6.0, height_mm: float = 12.0, *, seed: int = 3,
              shape: str = "rect", fraction: float = 0.5, **coeff_options) -> Path:
    """A two-phase model from a seeded synthetic section (``coeff_options``: CoeffOptions
    fields, e.g. bond_model="pfc")."""
    from hmadem.assembly import assemble
    from hmadem.lmp.coeffs import CoeffOptions
    from hmadem.lmp.folder import write_model
    from hmadem.image.synth import SynthParams, synthesize
    from hmadem.materials import load_library

    if shape == "rect":
        p = SynthParams(width_mm=width_mm, height_mm=height_mm, target_fraction=fraction,
                        seed=seed, min_size_mm=1.0, px_per_mm=10.0)
    else:
        p = SynthParams(diameter_mm=width_mm, target_fraction=fraction, seed=seed,
                        min_size_mm=1.0, px_per_mm=10.0)
    sec = synthesize(p)
    mix = load_library().mixture("ac5_neat")
    asm = assemble(sec.labels, sec.m_per_px, radius=R, shape=shape,
                   density={"aggregate": mix.aggregate.density, "matrix": mix.matrix.density})
    write_model(out, asm, _micro(mix), {"test": "hma", "seed": seed}, mixture=mix, figure=False,
                coeff_options=CoeffOptions(**coeff_options) if coeff_options else None)
    return out


def disk_model(out: Path, diameter: float) -> Path:
    """A single-phase matrix disk between two loading strips (IDT)."""
    from hmadem.assembly import single_phase_disk
    from hmadem.lmp.folder import write_model
    from hmadem.materials import load_library

    mix = load_library().mixture("ac5_neat")
    asm = single_phase_disk("matrix", diameter, R,
                            density={"aggregate": mix.aggregate.density, "matrix": mix.matrix.density})
    write_model(out, asm, _micro(mix), {"test": "idt"}, mixture=mix, figure=False)
    return out
