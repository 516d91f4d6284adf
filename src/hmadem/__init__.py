"""hmadem: image-based discrete element modelling of hot mix asphalt on LAMMPS.

The pipeline, one subpackage per stage:

- :mod:`hmadem.image`      section images -> phase maps and measurements; synthetic sections
- :mod:`hmadem.assembly`   phase maps -> typed, bonded disk assemblies
- :mod:`hmadem.lmp`        the LAMMPS engine, data/coefficient writers
- :mod:`hmadem.protocols`  virtual plate-loading tests
- :mod:`hmadem.post`       run outputs -> tables, figures, reports
- :mod:`hmadem.sweep`      parameter sweeps

and the paper's equations: :mod:`hmadem.materials` (Table 2), :mod:`hmadem.micro`
(Eqs. 9-17), :mod:`hmadem.lab` (Eqs. 1-6), :mod:`hmadem.correction` (Eqs. 18-22).
Importing ``hmadem`` loads none of the heavy libraries (LAMMPS, OpenCV, MDAnalysis).
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
