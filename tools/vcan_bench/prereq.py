"""Install and cache what the QEMU guest needs.

- `qemu-system-x86` and `busybox-static` are installed with apt
  (`--no-install-recommends`), with one `apt-get update` first.
- The generic kernel `linux-image-<abi>-amd64` is only downloaded
  (`apt-get download`); its image and a dozen modules are extracted into the
  cache, the image decompressed to a plain ELF.

The cache survives between runs: a second `setup` runs no apt at all.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from tools.vcan_bench import kernel

PACKAGES: dict[str, str] = {"qemu-system-x86_64": "qemu-system-x86", "busybox": "busybox-static"}
BUSYBOX_PATHS = ("/bin/busybox", "/usr/bin/busybox")
KERNEL_META = "linux-image-amd64"
APT_LOCK_WAIT = ["-o", "DPkg::Lock::Timeout=300"]


class PrereqError(Exception):
    """Something the bench needs is missing and cannot be installed; one line."""


def say(msg: str) -> None:
    print(f"vcan-bench: {msg}", file=sys.stderr, flush=True)


def cache_dir() -> Path:
    """/var/cache/aebd-vcan-bench for root, ~/.cache/aebd-vcan-bench otherwise."""
    if os.geteuid() == 0:
        return SYSTEM_CACHE
    return Path.home() / ".cache" / "aebd-vcan-bench"


@dataclass(frozen=True)
class GuestKit:
    """Everything needed to boot a guest."""

    qemu: Path
    busybox: Path
    vmlinux: Path
    abi: str
    modules: tuple[Path, ...]  # in insmod order


def is_static_elf(path: Path) -> bool:
    """True for an ELF executable without a PT_INTERP (dynamic loader) header."""
    with path.open("rb") as f:
        head = f.read(64)
        if head[:4] != kernel.ELF_MAGIC or head[4] != 2:  # 64-bit only
            return False
        (phoff,) = struct.unpack_from("<Q", head, 32)
        phentsize, phnum = struct.unpack_from("<HH", head, 54)
        f.seek(phoff)
        table = f.read(phentsize * phnum)
    return all(struct.unpack_from("<I", table, i * phentsize)[0] != 3 for i in range(phnum))


def find_qemu() -> Path | None:
    found = shutil.which("qemu-system-x86_64")
    return Path(found) if found else None


def find_busybox() -> Path | None:
    for p in BUSYBOX_PATHS:
        path = Path(p)
        if path.is_file() and is_static_elf(path):
            return path
    return None


SYSTEM_CACHE = Path("/var/cache/aebd-vcan-bench")


def cached_kernel() -> tuple[str, Path] | None:
    """(abi, directory) of the newest complete kernel in our cache, else in root's."""
    for base in dict.fromkeys((cache_dir(), SYSTEM_CACHE)):
        root = base / "kernel"
        ready = sorted(
            (p.parent for p in root.glob("*/ready.json") if os.access(p, os.R_OK)),
            key=lambda p: p.stat().st_mtime,
        )
        if ready:
            return ready[-1].name, ready[-1]
    return None


class _Apt:
    """apt-get with a single `update` per process."""

    def __init__(self) -> None:
        self.updated = False

    def _run(self, args: list[str], cwd: Path | None = None) -> None:
        if os.geteuid() != 0:
            raise PrereqError(f"need root to run apt-get {args[0]} (or install it yourself)")
        if shutil.which("apt-get") is None:
            raise PrereqError("no apt-get here: install qemu-system-x86 and busybox-static")
        cmd = ["apt-get", *APT_LOCK_WAIT, "-q", *args]
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            tail = (res.stderr.strip().splitlines() or ["(no output)"])[-1]
            raise PrereqError(f"{' '.join(cmd)} failed: {tail}")

    def update(self) -> None:
        if not self.updated:
            say("apt-get update")
            self._run(["update"])
            self.updated = True

    def install(self, packages: list[str]) -> None:
        self.update()
        say(f"apt-get install {' '.join(packages)}")
        self._run(["install", "-y", "--no-install-recommends", *packages])

    def download(self, package: str, dest: Path) -> None:
        self.update()
        say(f"apt-get download {package}")
        self._run(["download", package], cwd=dest)


def _kernel_package() -> str:
    res = subprocess.run(
        ["apt-cache", "depends", KERNEL_META], capture_output=True, text=True, check=False
    )
    for line in res.stdout.splitlines():
        dep = line.strip().removeprefix("Depends:").strip()
        if line.strip().startswith("Depends:") and dep.startswith("linux-image-"):
            return dep
    raise PrereqError(f"apt-cache depends {KERNEL_META} names no linux-image-<abi>-amd64")


def _prepare_kernel(apt: _Apt) -> tuple[str, Path]:
    package = _kernel_package()
    if not package.endswith("-amd64") or "cloud" in package:
        raise PrereqError(f"{package} is not the generic amd64 kernel (the cloud one lacks CAN)")
    debs = cache_dir() / "debs"
    debs.mkdir(parents=True, exist_ok=True)
    found = sorted(debs.glob(f"{package}_*.deb"))
    if not found:
        apt.download(package, debs)
        found = sorted(debs.glob(f"{package}_*.deb"))
        if not found:
            raise PrereqError(f"apt-get download {package} left no .deb in {debs}")
    abi = package.removeprefix("linux-image-")
    dest = cache_dir() / "kernel" / abi
    tmp = dest.with_name(abi + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    say(f"extracting kernel and modules from {found[-1].name}")
    ext = kernel.extract_deb(found[-1], tmp)
    order = kernel.load_order(kernel.GUEST_MODULES, ext.modules, ext.builtin)
    (tmp / "vmlinux").write_bytes(kernel.uncompressed_elf(ext.image.read_bytes()))
    ext.image.unlink()
    meta = {"abi": ext.abi, "deb": found[-1].name, "modules": order}
    (tmp / "ready.json").write_text(json.dumps(meta, indent=1))
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return abi, dest


def kit_from_cache(qemu: Path, busybox: Path, abi: str, kdir: Path) -> GuestKit:
    meta = json.loads((kdir / "ready.json").read_text())
    mods = tuple(kdir / "modules" / f"{m}.ko" for m in meta["modules"])
    missing = [str(m) for m in mods if not m.is_file()]
    if missing or not (kdir / "vmlinux").is_file():
        raise PrereqError(f"kernel cache {kdir} incomplete; remove it and run setup again")
    return GuestKit(qemu=qemu, busybox=busybox, vmlinux=kdir / "vmlinux", abi=abi, modules=mods)


def setup(install: bool = True) -> GuestKit:
    """Return a ready kit, installing and downloading what is missing when `install`."""
    apt = _Apt()
    qemu, busybox = find_qemu(), find_busybox()
    missing = [pkg for exe, pkg in PACKAGES.items() if (qemu, busybox)[exe == "busybox"] is None]
    if missing:
        if not install:
            raise PrereqError(f"missing {' '.join(missing)}: run python -m tools.vcan_bench setup")
        apt.install(missing)
        qemu, busybox = find_qemu(), find_busybox()
    if qemu is None:
        raise PrereqError("qemu-system-x86_64 not found after installing qemu-system-x86")
    if busybox is None:
        raise PrereqError("no static busybox in /bin or /usr/bin after installing busybox-static")
    cached = cached_kernel()
    if cached is None:
        if not install:
            raise PrereqError("no guest kernel cached: run `python -m tools.vcan_bench setup`")
        cached = _prepare_kernel(apt)
    return kit_from_cache(qemu, busybox, *cached)
