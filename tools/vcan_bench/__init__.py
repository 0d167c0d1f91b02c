"""A real SocketCAN bench: run a command where a kernel vcan0 exists.

Directly on a host whose kernel has vcan, otherwise in a throwaway QEMU guest
booted from Debian's generic kernel. See docs/vcan-bench.md.
"""
