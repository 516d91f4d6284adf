"""The reference paper's tables for the tests: re-exported from :mod:`hmadem.paper`.

The numbers are typed in once, exactly as printed, in src/hmadem/paper.py (the
reproduction workflow compares its results with them). The tests compare hmadem's
computations (Eqs. 9-22, the material library) with these printed numbers; nothing in
src/ derives them from anything.
"""

from hmadem.paper import TABLE2, TABLE3, TABLE4, TABLE5  # noqa: F401
