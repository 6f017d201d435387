"""Figures (:mod:`~maxload.show.plots`) and playback (:mod:`~maxload.show.viz`) of a solution.

Both import their heavy libraries inside the functions that need them, so
``import maxload`` stays fast and headless.  Every function takes the trajectory
(:class:`maxload.trajectory.Trajectory`) and the task it solves explicitly.

* :mod:`~maxload.show.motion`: the trajectory and task checks, arm positions at
  any time, full robot configurations along the prescribed base motion;
* :mod:`~maxload.show.plots`: the paper's figures (joint angles, velocities,
  torques with their bounds, base drive, Cartesian path, m_p(t_f));
* :mod:`~maxload.show.scene`: the meshcat scene (robot, payload sphere, tool path, keyframes);
* :mod:`~maxload.show.viz`: a meshcat server on 127.0.0.1 and live playback;
* :mod:`~maxload.show.html_export`: the same scene as one self-contained HTML page.
"""
