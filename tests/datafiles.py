"""The small real data files the tests use, named in one place."""

from pathlib import Path

DATA = Path(__file__).parent / "data"

LAB_IDT_CYCLIC = DATA / "lab" / "idt_cyclic_5hz.csv"  #: seeded 5 Hz IDT record
LAB_ITS_RAMP = DATA / "lab" / "its_ramp.csv"  #: seeded ITS ramp to failure
