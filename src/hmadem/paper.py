"""The reference paper's Tables 2-5, typed in once, exactly as printed.

Numbers only, no computation, units in the names (``E_mpa``, ``st_kpa`` ...), as the
paper prints them (Table 2 includes the two CNF matrix moduli as printed, swapped with
respect to Tables 3-5 and Eqs. 18/21: see docs/paper-consistency.md;
src/hmadem/data/materials.toml carries the consistent ones).

``tests/paper_tables.py`` re-exports these dicts for the tests; the reproduction
workflow (:mod:`hmadem.reproduce`) puts its results next to them.
"""

from __future__ import annotations

#: Table 2 as printed (E* of the two CNF matrices included as printed)
TABLE2 = {
    "limestone": dict(E_mpa=50000, sr_mpa=9.2, sc_mpa=55.1, phi_deg=47, nu=0.2),
    "ac5_neat": dict(E_mpa=391, st_kpa=448, sc_mpa=3.1, tau_kpa=850, phi_deg=30, nu=0.5),
    "ac5_cnf1_5": dict(E_mpa=472, st_kpa=861, sc_mpa=4.5, tau_kpa=1755, phi_deg=24, nu=0.5),
    "ac5_cnf6_5": dict(E_mpa=679, st_kpa=423, sc_mpa=3.0, tau_kpa=810, phi_deg=30, nu=0.5),
    "bond_kpa": {"limestone_ac5_neat": 224, "limestone_ac5_cnf1_5": 431,
                 "limestone_ac5_cnf6_5": 212},
}

#: Table 3: kn, ks in MPa-m; kpn, kps in "GPa-m" (really GPa/m); Sn, Ss in N; kPa; mu
TABLE3 = {
    "limestone": dict(kn=100000, ks=41667, sn=2337, ss=4674, mu=1.1),
    "ac5_neat": dict(kn=782, ks=261, sn=114, ss=216, mu=0.60),
    "ac5_cnf1_5": dict(kn=1358, ks=453, sn=219, ss=446, mu=0.50),
    "ac5_cnf6_5": dict(kn=944, ks=315, sn=107, ss=206, mu=0.55),
    "limestone_ac5_neat": dict(kpn=3079, kps=1026, sigma_pt=224, tau_po=448, mu=0.60),
    "limestone_ac5_cnf1_5": dict(kpn=5346, kps=1782, sigma_pt=431, tau_po=861, mu=0.50),
    "limestone_ac5_cnf6_5": dict(kpn=3717, kps=1239, sigma_pt=212, tau_po=423, mu=0.55),
}

#: Table 4: (mix, f Hz) -> (measured E* MPa, DEM E_c* MPa)
TABLE4 = {
    ("ac5_neat", 25): (6050, 5085), ("ac5_neat", 5): (3556, 3229), ("ac5_neat", 1): (1916, 2081),
    ("ac5_cnf1_5", 25): (8489, 6352), ("ac5_cnf1_5", 5): (5331, 4623),
    ("ac5_cnf1_5", 1): (3048, 3460),
    ("ac5_cnf6_5", 25): (5274, 3914), ("ac5_cnf6_5", 5): (3753, 3257),
    ("ac5_cnf6_5", 1): (2366, 2548),
}

#: Table 4's other columns: (mix, f Hz) -> (measured SD MPa, CV %, DEM SD MPa, CV %,
#: printed difference %)
TABLE4_SPREAD = {
    ("ac5_neat", 25): (939, 16, 648, 13, -16), ("ac5_neat", 5): (771, 22, 354, 11, -9),
    ("ac5_neat", 1): (400, 21, 169, 8, 9),
    ("ac5_cnf1_5", 25): (214, 3, 740, 12, -25), ("ac5_cnf1_5", 5): (760, 14, 265, 6, -13),
    ("ac5_cnf1_5", 1): (545, 18, 312, 9, 14),
    ("ac5_cnf6_5", 25): (920, 17, 395, 10, -26), ("ac5_cnf6_5", 5): (753, 20, 251, 8, -13),
    ("ac5_cnf6_5", 1): (268, 11, 259, 10, 8),
}

#: Table 5: mix -> (measured ICS kPa, DEM S_c kPa)
TABLE5 = {"ac5_neat": (5022, 4974), "ac5_cnf1_5": (6561, 6471), "ac5_cnf6_5": (4424, 4543)}

#: Table 5's other columns: mix -> (measured SD kPa, CV %, DEM SD kPa, CV %, printed
#: difference %)
TABLE5_SPREAD = {"ac5_neat": (504, 10, 288, 6, -1.0), "ac5_cnf1_5": (457, 7, 432, 7, -1.4),
                 "ac5_cnf6_5": (281, 6, 372, 8, 2.6)}

#: the frequencies of Table 4, Hz
TABLE4_FREQUENCIES_HZ = (25, 5, 1)

#: the paper's three mixtures, by their names in the bundled library, with its labels
MIXTURE_LABELS = {"ac5_neat": "AC5-neat", "ac5_cnf1_5": "AC5-1.5 % CNF",
                  "ac5_cnf6_5": "AC5-6.5 % CNF"}

__all__ = ["MIXTURE_LABELS", "TABLE2", "TABLE3", "TABLE4", "TABLE4_FREQUENCIES_HZ",
           "TABLE4_SPREAD", "TABLE5", "TABLE5_SPREAD"]
