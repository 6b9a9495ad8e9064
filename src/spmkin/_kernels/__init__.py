"""The compiled kernels of spmkin (numba), one module per concept.

The rooms (:mod:`spmkin.inverse`, :mod:`spmkin.forward`, :mod:`spmkin.redundant`,
:mod:`spmkin.fusion`, ...) hold the public API, the mathematics and the checks; the loops over
samples live here, so that every room calls them by a public name of this layer (``from
._kernels.forward import fk_sample``) and no module reaches for another's private names.

* :mod:`.jit`: the one jit policy (``kernel``, ``inline_kernel``, ``parallel_kernel``) and the
  one serial/parallel switch (``dispatch``, ``PARALLEL_THRESHOLD``);
* :mod:`.params`: the packed design parameters (``pack`` / ``unpack``, the layout defined once);
* :mod:`.vec3`: scalar 3-vector helpers;
* :mod:`.closure`, :mod:`.inverse`, :mod:`.forward`, :mod:`.redundant`, :mod:`.sensitivity`,
  :mod:`.global_search`, :mod:`.rotations`: the kernels of each room.

The layer depends only on numpy, numba and :mod:`spmkin.status`. Every kernel is compiled
lazily (``cache=True``): importing spmkin compiles nothing; the first compilation of a process
says so in one line on stderr (:func:`.jit.install_notice`).
"""
