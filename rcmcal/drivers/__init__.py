"""Hardware-facing drivers: declared options, camera frames with timestamps, recording.

Robot drivers execute joint trajectories; camera drivers deliver timestamped frames. Both are
plugin kinds (:mod:`rcmcal.plugin.hookspecs`) that declare their options
(:class:`~rcmcal.drivers.options.DriverOption`), so ``rcmcal plugins`` can list them and a bad
value is one line, exit 2. Heavy vendor libraries (pypylon, pybullet) are imported only inside
the plugin that needs them.
"""
