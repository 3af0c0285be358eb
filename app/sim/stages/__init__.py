"""The stages of the pipeline (:mod:`app.sim.pipeline`). ``sense``, ``extract``, ``estimate``,
``laws`` and ``act`` hold one kind of stage each (those of the eye-in-hand IBVS and PBVS
loops); a family of loops whose stages belong together has its own module: ``joint_dynamics``
(the structures of Section III), ``station`` (the point tasks of IV-A), ``stereo`` (the fixed
stereo cameras of V-E). A new capability is a new class in one of them."""
