"""Guest kernel preparation: pick what a Debian generic kernel package holds.

Pure file work, no apt and no QEMU: extract the kernel image and the few
modules the guest needs from a `linux-image-<abi>-amd64` .deb, decompress the
bzImage's xz payload into a plain ELF (saves ~2.5 s of in-guest decompression
under emulation), and order the modules by their `depends=` fields.
"""

from __future__ import annotations

import lzma
import subprocess
import tarfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

# Modules the guest needs, by module name (dashes and underscores are equal).
GUEST_MODULES: tuple[str, ...] = (
    "virtio_pci",
    "virtio_console",
    "9pnet",
    "9pnet_virtio",
    "netfs",
    "fscache",
    "9p",
    "overlay",
    "can",
    "can_raw",
    "can_bcm",
    "can_dev",
    "vcan",
)

XZ_MAGIC = b"\xfd7zXZ\x00"
ELF_MAGIC = b"\x7fELF"


class KernelError(Exception):
    """The kernel package does not hold what the guest needs."""


def norm(name: str) -> str:
    """Module names compare with dashes and underscores equal."""
    return name.replace("-", "_")


@dataclass(frozen=True)
class ExtractedKernel:
    """What `extract_deb` put into a directory."""

    abi: str
    image: Path  # bzImage as shipped
    modules: dict[str, Path]  # normalised module name -> .ko
    builtin: frozenset[str]  # normalised names of built-in modules


def extract_deb(deb: Path, dest: Path, wanted: Iterable[str] = GUEST_MODULES) -> ExtractedKernel:
    """Stream the .deb's data tar and keep only vmlinuz, modules.builtin and .ko files.

    All .ko files under kernel/net/9p, fs/9p, fs/netfs, fs/fscache, fs/overlayfs,
    net/can, drivers/net/can and drivers/virtio|char are kept (they are small), the
    dependency walk then picks the ones actually loaded.
    """
    keep_dirs = (
        "/kernel/net/9p/",
        "/kernel/fs/9p/",
        "/kernel/fs/netfs/",
        "/kernel/fs/fscache/",
        "/kernel/fs/overlayfs/",
        "/kernel/net/can/",
        "/kernel/drivers/net/can/",
        "/kernel/drivers/virtio/",
        "/kernel/drivers/char/",
    )
    dest.mkdir(parents=True, exist_ok=True)
    mods_dir = dest / "modules"
    mods_dir.mkdir(exist_ok=True)
    proc = subprocess.Popen(["dpkg-deb", "--fsys-tarfile", str(deb)], stdout=subprocess.PIPE)
    assert proc.stdout is not None
    image: Path | None = None
    abi = ""
    builtin: set[str] = set()
    modules: dict[str, Path] = {}
    try:
        with tarfile.open(fileobj=proc.stdout, mode="r|") as tar:
            for member in tar:
                name = member.name.removeprefix(".")
                if not member.isfile():
                    continue
                if name.startswith("/boot/vmlinuz-"):
                    abi = name.removeprefix("/boot/vmlinuz-")
                    image = dest / "vmlinuz"
                    _write_member(tar, member, image)
                elif name.startswith("/lib/modules/") and name.endswith("/modules.builtin"):
                    data = _read_member(tar, member)
                    for line in data.decode().splitlines():
                        builtin.add(norm(Path(line.strip()).name.removesuffix(".ko")))
                elif name.endswith((".ko", ".ko.xz")) and any(d in name for d in keep_dirs):
                    base = Path(name).name
                    mod = norm(base.removesuffix(".xz").removesuffix(".ko"))
                    data = _read_member(tar, member)
                    if base.endswith(".xz"):
                        data = lzma.decompress(data)
                    path = mods_dir / f"{mod}.ko"
                    path.write_bytes(data)
                    modules[mod] = path
    finally:
        proc.stdout.close()
        rc = proc.wait()
    if rc != 0:
        raise KernelError(f"dpkg-deb --fsys-tarfile {deb} failed with status {rc}")
    if image is None:
        raise KernelError(f"{deb} holds no /boot/vmlinuz-*")
    missing = [m for m in wanted if norm(m) not in modules and norm(m) not in builtin]
    if missing:
        raise KernelError(f"{deb} lacks modules {', '.join(missing)} (neither .ko nor built in)")
    return ExtractedKernel(abi=abi, image=image, modules=modules, builtin=frozenset(builtin))


def _read_member(tar: tarfile.TarFile, member: tarfile.TarInfo) -> bytes:
    f = tar.extractfile(member)
    if f is None:
        raise KernelError(f"cannot read {member.name}")
    return f.read()


def _write_member(tar: tarfile.TarFile, member: tarfile.TarInfo, path: Path) -> None:
    path.write_bytes(_read_member(tar, member))


def uncompressed_elf(bzimage: bytes) -> bytes:
    """The vmlinux ELF inside an xz-compressed bzImage (trailing data tolerated)."""
    start = bzimage.find(XZ_MAGIC)
    while start >= 0:
        dec = lzma.LZMADecompressor(format=lzma.FORMAT_XZ)
        try:
            out = dec.decompress(bzimage[start:])
        except lzma.LZMAError:
            out = b""
        if out.startswith(ELF_MAGIC):
            return out
        start = bzimage.find(XZ_MAGIC, start + 1)
    raise KernelError("no xz-compressed ELF payload found in the kernel image")


def modinfo_depends(ko: bytes) -> list[str]:
    """The `depends=` list of a module, read from its .modinfo strings."""
    marker = b"depends="
    pos = ko.find(b"\x00" + marker)
    if pos < 0:
        return []
    end = ko.find(b"\x00", pos + 1)
    value = ko[pos + 1 + len(marker) : end].decode(errors="replace")
    return [norm(v) for v in value.split(",") if v]


def load_order(
    wanted: Iterable[str], modules: dict[str, Path], builtin: frozenset[str]
) -> list[str]:
    """Modules to insmod, dependencies first; built-in ones are skipped."""
    order: list[str] = []
    seen: set[str] = set()

    def visit(name: str, chain: tuple[str, ...]) -> None:
        if name in seen or name in builtin:
            return
        if name in chain:
            raise KernelError(f"module dependency cycle: {' -> '.join((*chain, name))}")
        path = modules.get(name)
        if path is None:
            raise KernelError(f"module {name} needed by {chain[-1] if chain else 'guest'} missing")
        for dep in modinfo_depends(path.read_bytes()):
            visit(dep, (*chain, name))
        seen.add(name)
        order.append(name)

    for mod in wanted:
        visit(norm(mod), ())
    return order
