"""The paper's Eqs. 1-6: IDT E* and Poisson's ratio (Kim et al., with Hondros'
coefficients for any geometry) and the strengths from failure loads, SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..units import MM
from .checks import as_array, as_output, first_bad, positive_array, positive_scalar, single_value

__all__ = ["IDTCoefficients", "KIM_150MM", "circle_area", "idt_coefficients",
           "idt_dynamic_modulus", "idt_gauge_deformations", "idt_poisson_ratio",
           "indirect_compressive_strength", "indirect_tensile_strength", "shear_strength",
           "strength_from_load"]

# ------------------------------------------------------------------- Eq. 1: IDT E*


@dataclass(frozen=True)
class IDTCoefficients:
    """Coefficients of Eq. 1 for one IDT geometry.

    beta1, beta2 (vertical gauge) and gamma1, gamma2 (horizontal gauge) are lengths in
    metres: the integrals over the gauge length of Hondros' dimensionless stresses
    (see :func:`idt_coefficients`). They hold only for the strip width, specimen
    diameter and gauge length they were computed for, which they carry.
    """

    beta1: float
    beta2: float
    gamma1: float
    gamma2: float
    strip_width_m: float
    diameter_m: float
    gauge_m: float
    source: str = ""

    def __post_init__(self) -> None:
        # the checks of every Eq. 1-6 input (lab.checks)
        for name in ("beta1", "beta2", "gamma1", "gamma2"):
            single_value("IDTCoefficients", name, as_array("IDTCoefficients", name, getattr(self, name)))
        for name in ("strip_width_m", "diameter_m", "gauge_m"):
            positive_scalar("IDTCoefficients", name, getattr(self, name))
        if self.determinant == 0:
            raise InputError("IDTCoefficients(): beta1*gamma2 - beta2*gamma1 must not be 0")

    @property
    def determinant(self) -> float:
        """beta1 gamma2 - beta2 gamma1, m^2 (numerator of Eq. 1)."""
        return self.beta1 * self.gamma2 - self.beta2 * self.gamma1

    def to_dict(self) -> dict[str, Any]:
        return {
            "beta1_m": self.beta1,
            "beta2_m": self.beta2,
            "gamma1_m": self.gamma1,
            "gamma2_m": self.gamma2,
            "strip_width_m": self.strip_width_m,
            "diameter_m": self.diameter_m,
            "gauge_m": self.gauge_m,
            "source": self.source,
        }


#: The paper's coefficients (Kim et al.): 19 mm strip, 150 mm diameter, 50.8 mm gauge.
KIM_150MM = IDTCoefficients(
    beta1=-0.0202307,
    beta2=-0.0062774,
    gamma1=0.0054818,
    gamma2=0.0174723,
    strip_width_m=19 * MM,
    diameter_m=150 * MM,
    gauge_m=50.8 * MM,
    source="paper Eq. 1 (Kim et al.): 19 mm strip, 150 mm diameter, 50.8 mm gauge",
)

_SIGNS = ("kim", "magnitude")


def _check_strip(func: str, strip_width_m: float, coeffs: IDTCoefficients) -> None:
    if abs(strip_width_m - coeffs.strip_width_m) > 0.01 * coeffs.strip_width_m:
        raise InputError(
            f"{func}(): strip_width_m must match the coefficients' strip width "
            f"({coeffs.strip_width_m / MM:g} mm), got {strip_width_m / MM:g} mm; build "
            "coefficients for this geometry with idt_coefficients()"
        )


def _signed_deformations(func: str, dv_m: Any, dh_m: Any, signs: str):
    if signs not in _SIGNS:
        raise InputError(f"{func}(): signs must be one of {_SIGNS}, got {signs!r}")
    dv = as_array(func, "dv_m", dv_m)
    dh = as_array(func, "dh_m", dh_m)
    if signs == "magnitude":
        if np.any(dv <= 0):
            raise InputError(
                f"{func}(): dv_m must be a positive magnitude with signs='magnitude', "
                f"got {first_bad(dv_m, dv <= 0)}"
            )
        if np.any(dh <= 0):
            raise InputError(
                f"{func}(): dh_m must be a positive magnitude with signs='magnitude', "
                f"got {first_bad(dh_m, dh <= 0)}"
            )
        return -dv, dh
    if np.any(dv >= 0):
        raise InputError(
            f"{func}(): dv_m must be negative (vertical shortening, Kim's sign "
            f"convention; pass signs='magnitude' for magnitudes), got {first_bad(dv_m, dv >= 0)}"
        )
    if np.any(dh <= 0):
        raise InputError(
            f"{func}(): dh_m must be positive (horizontal extension), got "
            f"{first_bad(dh_m, dh <= 0)}"
        )
    return dv, dh


def idt_dynamic_modulus(
    load_n: Any,
    strip_width_m: float,
    thickness_m: Any,
    dv_m: Any,
    dh_m: Any,
    coeffs: IDTCoefficients = KIM_150MM,
    *,
    signs: str = "kim",
) -> float | np.ndarray:
    """Dynamic modulus from an IDT test, Eq. 1 (Kim et al.), Pa.

    E* = 2 P / (pi a d) * (beta1 gamma2 - beta2 gamma1) / (gamma2 D_V - beta2 D_H)

    load_n: load (amplitude) P, N, positive (compression along the vertical diameter).
    strip_width_m: loading strip width a, m (must match ``coeffs``).
    thickness_m: specimen thickness d, m.
    dv_m, dh_m: vertical and horizontal deformation (amplitudes) over the gauge length,
    m. With ``signs="kim"`` (default) they carry the signs of the elastic solution:
    D_V < 0 (the vertical diameter shortens), D_H > 0 (the horizontal one extends).
    With ``signs="magnitude"`` both are positive magnitudes and the signs are applied
    here. Either way a physically loaded specimen gives a positive modulus.

    Arrays broadcast; a scalar result is a float.
    """
    func = "idt_dynamic_modulus"
    if not isinstance(coeffs, IDTCoefficients):
        raise InputError(
            f"{func}(): coeffs must be an IDTCoefficients, got {type(coeffs).__name__}"
        )
    p = positive_array(func, "load_n", load_n)
    a = positive_scalar(func, "strip_width_m", strip_width_m)
    d = positive_array(func, "thickness_m", thickness_m)
    _check_strip(func, a, coeffs)
    dv, dh = _signed_deformations(func, dv_m, dh_m, signs)
    c = coeffs
    denom = c.gamma2 * dv - c.beta2 * dh
    if np.any(denom == 0):
        raise InputError(f"{func}(): gamma2*dv_m - beta2*dh_m must not be 0")
    e = 2.0 * p / (math.pi * a * d) * c.determinant / denom
    return as_output(e)


def idt_poisson_ratio(
    dv_m: Any, dh_m: Any, coeffs: IDTCoefficients = KIM_150MM, *, signs: str = "kim"
) -> float | np.ndarray:
    """Poisson's ratio from the same IDT readings (Kim et al.), -.

    From D_V = k (beta1 + nu beta2) and D_H = k (gamma1 + nu gamma2), with
    k = 2 P / (pi a d E):  nu = (beta1 D_H - gamma1 D_V) / (gamma2 D_V - beta2 D_H).
    Signs as in :func:`idt_dynamic_modulus`.
    """
    func = "idt_poisson_ratio"
    dv, dh = _signed_deformations(func, dv_m, dh_m, signs)
    c = coeffs
    return as_output((c.beta1 * dh - c.gamma1 * dv) / (c.gamma2 * dv - c.beta2 * dh))


def idt_gauge_deformations(
    load_n: float,
    modulus_pa: float,
    poisson_ratio: float,
    thickness_m: float,
    coeffs: IDTCoefficients = KIM_150MM,
) -> tuple[float, float]:
    """Forward model of Eq. 1: (D_V, D_H) in m of an elastic disk, Kim's signs.

    D_V = k (beta1 + nu beta2) < 0, D_H = k (gamma1 + nu gamma2), k = 2 P / (pi a d E)
    (plane stress, Hondros). Useful to design a test or to check a reduction.
    """
    func = "idt_gauge_deformations"
    p = positive_scalar(func, "load_n", load_n)
    e = positive_scalar(func, "modulus_pa", modulus_pa)
    nu = single_value(func, "poisson_ratio", as_array(func, "poisson_ratio", poisson_ratio))
    if not -1.0 < nu < 1.0:
        raise InputError(f"{func}(): poisson_ratio must be in (-1, 1) (plane stress), got {nu!r}")
    d = positive_scalar(func, "thickness_m", thickness_m)
    k = 2.0 * p / (math.pi * coeffs.strip_width_m * d * e)
    return k * (coeffs.beta1 + nu * coeffs.beta2), k * (coeffs.gamma1 + nu * coeffs.gamma2)


def _hondros(s: np.ndarray | float, radius: float, alpha: float, axis: str):
    """Hondros' dimensionless stresses (f_x, f_y) on a diameter of a strip-loaded disk.

    sigma = 2 P / (pi a t) * f, with the load along y over a strip subtending 2 alpha.
    ``axis="h"``: point (s, 0) on the horizontal diameter; ``"v"``: (0, s).
    """
    q = (np.asarray(s, dtype=float) / radius) ** 2
    if axis == "h":
        a_ = (1 - q) * math.sin(2 * alpha) / (1 + 2 * q * math.cos(2 * alpha) + q * q)
        b_ = np.arctan((1 - q) / (1 + q) * math.tan(alpha))
    else:
        a_ = (1 - q) * math.sin(2 * alpha) / (1 - 2 * q * math.cos(2 * alpha) + q * q)
        b_ = np.arctan((1 + q) / (1 - q) * math.tan(alpha))
    return a_ - b_, -(a_ + b_)


def idt_coefficients(
    strip_width_m: float = 19 * MM, diameter_m: float = 150 * MM, gauge_m: float = 50.8 * MM
) -> IDTCoefficients:
    """beta1, beta2, gamma1, gamma2 of Eq. 1 for any IDT geometry (Hondros, plane stress).

    The gauge-length deformations of an elastic disk of modulus E and Poisson's ratio
    nu are integrals of Hondros' stresses: with sigma = 2P/(pi a d) f,
    D_V = 2P/(pi a d E) (beta1 + nu beta2), beta1 = int f_y dy, beta2 = -int f_x dy
    over the vertical gauge; D_H likewise with gamma1 = int f_x dx, gamma2 = -int f_y
    dx over the horizontal gauge (both centred). The strip subtends 2 alpha with
    sin(alpha) = a / D. For the paper's geometry this reproduces :data:`KIM_150MM` to
    about 0.03 %.
    """
    from scipy.integrate import quad

    func = "idt_coefficients"
    a = positive_scalar(func, "strip_width_m", strip_width_m)
    dia = positive_scalar(func, "diameter_m", diameter_m)
    g = positive_scalar(func, "gauge_m", gauge_m)
    if a >= dia / 2:
        raise InputError(f"{func}(): strip_width_m must be below half the diameter, got {a!r}")
    if g >= dia:
        raise InputError(f"{func}(): gauge_m must be shorter than the diameter, got {g!r}")
    radius = dia / 2
    alpha = math.asin(a / dia)
    h = g / 2

    def integral(axis: str, comp: int) -> float:
        val, _ = quad(lambda s: _hondros(s, radius, alpha, axis)[comp], -h, h, limit=200)
        return float(val)

    return IDTCoefficients(
        beta1=integral("v", 1),
        beta2=-integral("v", 0),
        gamma1=integral("h", 0),
        gamma2=-integral("h", 1),
        strip_width_m=a,
        diameter_m=dia,
        gauge_m=g,
        source="computed: Hondros plane-stress solution integrated over the gauge",
    )


# ------------------------------------------------------------------ Eqs. 2-6: strengths


def indirect_tensile_strength(peak_load_n: Any, diameter_m: Any, thickness_m: Any):
    """Indirect tensile strength, Eq. 2: ITS = 2 P / (pi D t), Pa.

    peak_load_n: load at failure P, N; diameter_m: D, m; thickness_m: t, m.
    """
    func = "indirect_tensile_strength"
    p = positive_array(func, "peak_load_n", peak_load_n)
    d = positive_array(func, "diameter_m", diameter_m)
    t = positive_array(func, "thickness_m", thickness_m)
    return as_output(2.0 * p / (math.pi * d * t))


def indirect_compressive_strength(peak_load_n: Any, diameter_m: Any, thickness_m: Any):
    """Indirect compressive strength, Eq. 3: ICS = 6 P / (pi D t), Pa."""
    func = "indirect_compressive_strength"
    p = positive_array(func, "peak_load_n", peak_load_n)
    d = positive_array(func, "diameter_m", diameter_m)
    t = positive_array(func, "thickness_m", thickness_m)
    return as_output(6.0 * p / (math.pi * d * t))


def strength_from_load(load_n: Any, area_m2: Any):
    """Uniaxial strength, Eqs. 4-5: sigma = P / A, Pa.

    Used for the direct tensile strength and the AM-aggregate bond strength (Eq. 4,
    failure load over the cross-section, e.g. 645 mm^2 for the dogbone) and for the
    uniaxial compressive strength (Eq. 5).
    """
    func = "strength_from_load"
    p = positive_array(func, "load_n", load_n)
    a = positive_array(func, "area_m2", area_m2)
    return as_output(p / a)


def shear_strength(load_n: Any, area_m2: Any):
    """Direct shear strength, Eq. 6: tau = P_s / A_s, Pa (A_s: sheared area, m^2)."""
    func = "shear_strength"
    p = positive_array(func, "load_n", load_n)
    a = positive_array(func, "area_m2", area_m2)
    return as_output(p / a)


def circle_area(diameter_m: float) -> float:
    """pi D^2 / 4, m^2 (cross-section of a cylinder of diameter D)."""
    d = positive_scalar("circle_area", "diameter_m", diameter_m)
    return math.pi * d * d / 4.0

