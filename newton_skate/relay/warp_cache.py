"""Carry Warp's kernel cache between GPU machines: pack it into tar parts that fit the copy-back limit, unpack.

A fresh GPU machine compiles every Warp module again (~3 minutes for the skating env on an H100). Warp looks for
compiled modules in ``warp.config.kernel_cache_dir``, which must be set before ``wp.init()``; Warp 1.19 also reads
the ``WARP_CACHE_PATH`` environment variable (``warp/_src/build.py: init_kernel_cache``) as a *base* folder and
uses ``$WARP_CACHE_PATH/<warp version>/`` (since Warp 1.13). The GPU relay script sets
``WARP_CACHE_PATH=<repo>/.warp_cache`` (git-ignored), so the cache is ``.warp_cache/1.19.0/``. A module is
loaded from the cache when its binary (``.cubin``/``.ptx``/``.o``) and ``.meta`` exist in
``<cache>/<module id>/``; the generated sources (``.cu``/``.cpp``) are not needed, so ``pack`` leaves them out
by default. Module ids hash the kernel source, options and Warp version, so a cache from another code version
is simply not hit (no wrong binaries).

``pack(cache_dir, out_dir)`` writes ``warp_cache.tgz.part00``, ``part01``, ... (each <= ``PART_BYTES``);
``unpack(parts_dir, cache_dir)`` concatenates and extracts them; ``install_parts(parts, repo)`` puts parts that came
back from a GPU machine into ``repo/.warp_cache_parts/`` (replacing older ones), where the next window carries them.
"""

from __future__ import annotations

import io
import os
import shutil
import tarfile
from pathlib import Path

PART_BYTES = 16 * 1024 * 1024 - 64 * 1024
"""Largest part: under the GPU machine's 16 MiB per-file copy-back limit."""
PART_PREFIX = "warp_cache.tgz.part"
SOURCE_SUFFIXES = (".cu", ".cpp", ".h")


def pack(cache_dir: str | os.PathLike, out_dir: str | os.PathLike, *, max_parts: int = 4,
         include_sources: bool = False) -> list[Path]:
    """Pack ``cache_dir`` into ``out_dir/warp_cache.tgz.partNN``; raise if it needs more than ``max_parts`` parts."""
    cache_dir, out_dir = Path(cache_dir), Path(out_dir)
    if not cache_dir.is_dir():
        raise FileNotFoundError(f"Warp kernel cache {cache_dir} does not exist")
    buffer = io.BytesIO()
    count = 0
    with tarfile.open(fileobj=buffer, mode="w:gz", compresslevel=6) as tar:
        for path in sorted(cache_dir.rglob("*")):
            if not path.is_file() or (not include_sources and path.suffix in SOURCE_SUFFIXES):
                continue
            tar.add(path, arcname=str(path.relative_to(cache_dir)))
            count += 1
    data = buffer.getvalue()
    parts = max(1, -(-len(data) // PART_BYTES))
    if parts > max_parts:
        raise ValueError(f"the packed cache is {len(data) / 2**20:.1f} MiB ({count} files): {parts} parts of "
                         f"{PART_BYTES / 2**20:.2f} MiB, more than max_parts={max_parts}")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for index in range(parts):
        path = out_dir / f"{PART_PREFIX}{index:02d}"
        path.write_bytes(data[index * PART_BYTES:(index + 1) * PART_BYTES])
        written.append(path)
    return written


def unpack(parts_dir: str | os.PathLike, cache_dir: str | os.PathLike) -> int:
    """Extract the parts in ``parts_dir`` into ``cache_dir``; return the number of files extracted."""
    parts = sorted(Path(parts_dir).glob(f"{PART_PREFIX}*"))
    if not parts:
        raise FileNotFoundError(f"no {PART_PREFIX}NN files in {parts_dir}")
    data = b"".join(p.read_bytes() for p in parts)
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    try:
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
            members = [m for m in tar.getmembers() if m.isfile()]
            tar.extractall(cache_dir, members=members, filter="data")
    except (tarfile.TarError, EOFError, OSError) as error:
        raise ValueError(f"the cache parts in {parts_dir} are incomplete or corrupted ({error})") from error
    return len(members)


def install_parts(parts: list[Path], repo: str | os.PathLike) -> Path:
    """Copy cache parts (from a GPU call's files) into ``repo/.warp_cache_parts/``, replacing the older parts (a cache
    is one set of parts: mixing two would not join); returns that folder."""
    if not parts:
        raise ValueError("no warp_cache.tgz.partNN to install")
    target = Path(repo) / ".warp_cache_parts"
    if target.is_dir():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for part in sorted(parts, key=lambda path: path.name):
        shutil.copy(part, target / part.name)
    return target
