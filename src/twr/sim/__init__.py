"""Running the closed loop: the loop as data (:mod:`.loop`), the engines (:mod:`.engines`: numpy
RK4, libtwr, DOP853) and the C binding (:mod:`.c`), the one :func:`~.simulate.simulate` call and
its :class:`~.trajectory.Trajectory`, the metrics accumulated at every step
(:mod:`.stepmetrics`), RK4's stability check (:mod:`.numerics`), chunked and batched runs
(:mod:`.chunking`, :mod:`.batching`), and the other physics: wheel slip (:mod:`.slip`) and
MuJoCo (:mod:`.mujoco`)."""
