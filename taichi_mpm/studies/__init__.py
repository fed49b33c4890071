"""Studies: many cases run and tabulated, one module per study (``exact`` holds two), each with
its :class:`~taichi_mpm.studies.study.Study` record; :mod:`.catalogue` lists the records
(``CATALOGUE``, ``STUDIES``) and writes a study's outputs through its record (``write_study``)."""
