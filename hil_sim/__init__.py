"""hil_sim: vehicle, tyre, wheel, hydraulics and sensor emulation on the aebd CAN bus."""
