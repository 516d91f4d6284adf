"""The LAMMPS side: engine start-up, data/coefficient writers, plain-deck runner.

:mod:`hmadem.lmp.engine` is the only module that imports the ``lammps`` Python module.
"""
