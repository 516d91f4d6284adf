"""The LAMMPS side: the model folder, the build chain, engine start-up, the run driver.

- :mod:`hmadem.lmp.folder`    :class:`~hmadem.lmp.folder.ModelFolder`: the model folder's
  files, writing, typed reading and checks (the one owner of the format)
- :mod:`hmadem.lmp.build`     :func:`~hmadem.lmp.build.build_model`: section or single
  phase + mixture + options + calibration -> model folder
- :mod:`hmadem.lmp.datafile`, :mod:`hmadem.lmp.coeffs`, :mod:`hmadem.lmp.springs`: the
  data file and coefficient writers and readers the folder uses
- :mod:`hmadem.lmp.timestep`  the stable time step; :mod:`hmadem.lmp.driver` the runs

:mod:`hmadem.lmp.engine` is the only module that imports the ``lammps`` Python module.
"""
