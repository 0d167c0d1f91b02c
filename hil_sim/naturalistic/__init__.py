"""Naturalistic replay: real car-following episodes through aebd (docs/naturalistic.md)."""
