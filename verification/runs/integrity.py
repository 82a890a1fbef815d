"""Checksums of the results files the harness trusts: the scene-run cache (results/cache/), the
level cache (results/levels/) and the stored references (verification/references/).

A file's SHA-256 is recorded beside it when it enters the cache or the store, as `<file>.sha256` in
the format of coreutils' `sha256sum` (`<hex>  <name>`, so `cd DIR && sha256sum -c F.h5.sha256`
checks one by hand), and compared before the file is read. HDF5 checks little of a file on its
own: a truncated file fails to open, but a flipped byte in a dataset's values reads back as a
different number without any error; the checksum sees both.

A file without a recorded checksum (made before checksums existed, or when the harness was killed
between the solver's rename and the recording) is trusted once if it opens and reads in full, and
its checksum is recorded then (`adopt`); one that does not read is treated like a mismatch.
"""
from __future__ import annotations

import dataclasses
import datetime
import hashlib
import os
import re
from pathlib import Path

SUFFIX = ".sha256"
_LINE = re.compile(r"^([0-9a-f]{64}) [ *](.+)$")


def sidecar(path: Path) -> Path:
    """Where `path`'s checksum is recorded: `<path>.sha256`."""
    path = Path(path)
    return path.with_name(path.name + SUFFIX)


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def record(path: Path, digest: str | None = None) -> str:
    """Record `path`'s checksum (computed unless given) beside it, atomically; returns it."""
    path = Path(path)
    digest = digest or sha256_of(path)
    side = sidecar(path)
    tmp = side.with_name(f"{side.name}.part{os.getpid()}")
    try:
        tmp.write_text(f"{digest}  {path.name}\n")
        tmp.replace(side)
    finally:
        tmp.unlink(missing_ok=True)
    return digest


@dataclasses.dataclass(frozen=True)
class Check:
    status: str        # "ok" | "unrecorded" (no checksum beside it) | "mismatch" | "unreadable"
    detail: str = ""   # one line: what differs, or why it could not be read

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def bad(self) -> bool:
        return self.status in ("mismatch", "unreadable")


def recorded(path: Path) -> str | None:
    """The checksum recorded for `path` (None: none recorded). A sidecar that is not one line of
    `sha256sum` output for this file raises ValueError."""
    side = sidecar(path)
    try:
        text = side.read_text()
    except FileNotFoundError:
        return None
    except UnicodeDecodeError:
        raise ValueError(f"{side} is not a checksum line") from None
    m = _LINE.match(text.strip())
    if not m or "\n" in text.strip() or m.group(2) != Path(path).name:
        raise ValueError(f"{side} is not a checksum line for {Path(path).name}")
    return m.group(1)


def check(path: Path) -> Check:
    """Compare `path` with its recorded checksum."""
    try:
        want = recorded(path)
    except (OSError, ValueError) as e:
        return Check("mismatch", one_line(e))
    if want is None:
        return Check("unrecorded")
    try:
        have = sha256_of(path)
    except OSError as e:
        return Check("unreadable", one_line(e))
    if have != want:
        return Check("mismatch", f"checksum mismatch (sha256 recorded {want[:12]}..., the file now {have[:12]}...)")
    return Check("ok")


def adopt(path: Path, read) -> tuple[object | None, str]:
    """For a file without a recorded checksum: `read(path)` it in full; when that works, record the
    checksum and return (what read returned, ""), else (None, why it could not be read). The
    exceptions caught are those of a damaged file (h5py raises OSError, KeyError or ValueError)."""
    digest = sha256_of(path)  # of the bytes that are then read and trusted
    try:
        value = read(path)
    except (OSError, KeyError, ValueError, TypeError, IndexError) as e:
        return None, f"unreadable ({type(e).__name__}: {one_line(e)})"
    try:
        record(path, digest)
    except OSError:
        pass  # a read-only store: trusted for this run, checked again (and recorded) next time
    return value, ""


def set_aside(path: Path) -> Path:
    """Rename a damaged `path` (and its checksum and .json, when there) to `<name>.bad-<UTC time>`
    beside it: kept for a look, out of the cache's way. Returns the new name of `path`."""
    path = Path(path)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    new = path.with_name(f"{path.name}.bad-{stamp}")
    path.replace(new)
    for companion in (sidecar(path), path.with_suffix(".json")):
        if companion.exists():
            companion.replace(companion.with_name(f"{companion.name}.bad-{stamp}"))
    return new


def one_line(e: object) -> str:
    """An exception's message on one line (h5py's can span several)."""
    return " ".join(str(e).split())
