"""Driving a robot over LCM: the driver contract (docs/hardware.md), the simulated
robot server of ``ej-drake robot``, the controller of ``ej-drake control``, the
watchdog and safe law, timing statistics and recorded runs."""
