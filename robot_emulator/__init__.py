"""Robot emulators: a process per robot that is the robot's firmware.

Each takes its body from the world server (it is just another client of the
world's sense/act contract: it subscribes to its robot's sense key and
publishes that robot's act) and answers the hardware gateway in the robot's
own protocol: the e-puck's advanced sercom on a pty (``sercom``), or the
e-puck2's I2C frames on a fake bus at the smbus2 layer (``i2c``). ``body``
turns the world's true range ring into raw IR values through the inverse
calibration curve, with noise, and integrates the step counters.
"""
