"""Sensors on the bus: radar model, frame schedule and fault injection (shared codec)."""
