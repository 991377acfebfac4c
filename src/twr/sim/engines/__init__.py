"""Simulation engines: each module exposes ``run(initial_states, spec) -> EngineResult``.

- :mod:`~twr.sim.engines.numpy_rk4`: fixed-step RK4 in numpy, vectorised (the readable reference);
- :mod:`~twr.sim.engines.libtwr`: the same RK4 in C (the fast path);
- :mod:`~twr.sim.engines.scipy_reference`: scipy's adaptive DOP853 at tight tolerances.

``initial_states`` is an (N, 4) array of physical states and ``spec`` a validated
:class:`twr.sim.loop.LoopSpec`. A new engine is one module here plus one entry in
:func:`twr.sim.simulate.simulate`'s dispatch.
"""
