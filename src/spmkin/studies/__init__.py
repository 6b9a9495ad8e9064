"""The paper's studies, as the project runs them (see docs/CONVENTIONS.md):

- :mod:`.accuracy`: Monte Carlo accuracy of each estimator under sensor noise (paper 4.3);
- :mod:`.trajectory`: the singular trajectory, phi swept through the singularity (paper 5);
- :mod:`.maps`: dexterity and singularity maps over (psi, theta) (paper Fig. 2);
- :mod:`.timing`: per-call time of the 3-sensor and 4-sensor FKM (paper 5);
- :mod:`.stats`: intervals of fractions, quantiles and paired differences; verdict tiers;
- :mod:`.workspace`: predicted error over the whole workspace from a propagated covariance;
- :mod:`.estimators`, :mod:`.fusion_extra`: the estimators the studies compare;
- :mod:`.physics`: the singular trajectory driven through MuJoCo (paper 5, Fig. 6; extra
  ``sim``);
- :mod:`.power`: the power of the report's interval verdicts and the sample sizes it needs;
- :mod:`.figures`: the studies' figures (matplotlib);
- :mod:`.reproduce`: all of them in one report (``spmkin reproduce``): the claims as data,
  the report's prose, one function per section and the run, in separate modules.

The commands ``reproduce``, ``study`` and ``draw`` live in :mod:`spmkin.cli.studies`.

``import spmkin`` does not import this package; the CLI loads it when one of its commands
runs.
"""
