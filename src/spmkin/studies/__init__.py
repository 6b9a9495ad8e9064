"""The paper's studies, as the project runs them (see docs/CONVENTIONS.md):

- :mod:`.accuracy`: Monte Carlo accuracy of each estimator under sensor noise (paper 4.3);
- :mod:`.trajectory`: the singular trajectory, phi swept through the singularity (paper 5);
- :mod:`.maps`: dexterity and singularity maps over (psi, theta) (paper Fig. 2);
- :mod:`.timing`: per-call time of the 3-sensor and 4-sensor FKM (paper 5);
- :mod:`.stats`: intervals of fractions, quantiles and paired differences; verdict tiers;
- :mod:`.workspace`: predicted error over the whole workspace from a propagated covariance;
- :mod:`.reproduce`: all of them in one report (``spmkin reproduce``).
"""
