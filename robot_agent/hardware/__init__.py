"""Drivers for real robots, and what the hardware gateway builds from them.

Nothing here imports Zenoh or the world server: the drivers speak the robots'
own protocols (``sercom``: the e-puck's advanced sercom over Bluetooth serial;
``pipuck``: the e-puck2's I2C frames from a Pi-puck), ``models`` and
``calibration`` turn steps and raw IR values into SI units, ``tracker`` holds
the overhead tracking contract and ``gateway`` the period that turns a driver
reading into a :class:`~robot_agent.interfaces.SensePacket`. The Zenoh side is
``robot_agent.gateway_link``. Facts and their sources: ``docs/hardware.md``.
"""
