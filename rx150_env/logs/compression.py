"""Compressed ROS bags, decompressed within a byte budget: a 64 KB bag never becomes 2 GB.

``rosbags`` decompresses whatever a bag holds, in full, before anything looks at the size: a
ROS 2 bag with file compression (``.db3.zstd`` / ``.mcap.zstd``) is copied, decompressed, into
the temp folder; with message compression each message is decompressed in memory; an MCAP
file's compressed chunks and a ROS 1 bag's bz2 / lz4 chunks likewise. ``bounded_bag`` checks
every compressed part against one budget (``max_bytes``, default ``MAX_LOG_BYTES``) before or
while decompressing it, never after:

* a zstd frame that declares its content size (the frame header) is refused from the header;
* any other frame is decompressed as a stream, in 1 MiB blocks, and refused at the first block
  past the budget (a file-compressed storage file is counted this way before one byte of it is
  written to the temp folder; a message is held at most to the budget);
* an MCAP or ROS 1 chunk must also decompress to no more than the size its record declares.

ROS 2 bags with file or message compression are opened through a view: a temporary folder with
a ``metadata.yaml`` that says "uncompressed" and the storage files, decompressed within the
budget (file mode) or linked as they are (message mode, where ``bounded_bag`` hands back the
bounded per-message decoder to apply to each message's bytes).

Pure Python (``bz2``; ``zstd`` and ``lz4`` as ``rosbags`` installs them). No simulator.
"""

from __future__ import annotations

import bz2
import contextlib
import io
import os
import struct
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import yaml

from rx150_env.errors import LoadError
from rx150_env.logs.joint_log import MAX_LOG_BYTES
from rx150_env.yaml_io import load_yaml

__all__ = ["bounded_bag", "Budget"]

_BLOCK = 1 << 20
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_ROS1_MAGIC = b"#ROSBAG V2.0\n"
_METADATA_BYTES = 4 * 1024 * 1024


def _zstd() -> Any:
    try:
        from compression import zstd  # type: ignore[import-not-found]  # Python >= 3.14
    except ImportError:
        from backports import zstd  # type: ignore[import-not-found,no-redef]
    return zstd


class Budget:
    """Bytes still allowed to be decompressed for one bag (shared by all of its parts)."""

    def __init__(self, path: Path, max_bytes: int) -> None:
        self.path, self.limit, self.left = path, int(max_bytes), int(max_bytes)

    def refuse(self, what: str, size: int | None = None) -> LoadError:
        """The one error: which file, how much, the limit and how to change it."""
        grown = f"to {size} bytes" if size is not None else "past the limit"
        return LoadError(
            f"{str(self.path)!r}: {what} decompresses {grown}; a bag may decompress to at most "
            f"{self.limit} bytes (MAX_LOG_BYTES = {MAX_LOG_BYTES}; max_bytes= to change it): "
            "a compression bomb, or split the bag"
        )

    def take(self, n: int, what: str) -> None:
        """Spend ``n`` bytes, or raise ``refuse``."""
        if n > self.left:
            raise self.refuse(what, self.limit - self.left + n)
        self.left -= n


def _stream(
    opened: BinaryIO, budget: Budget, what: str, out: BinaryIO | None, cap: int | None = None
) -> int:
    """Decompress ``opened`` block by block into ``out`` (or nowhere), within the budget and
    ``cap`` (a chunk's declared size); returns the decompressed size."""
    total = 0
    try:
        while block := opened.read(_BLOCK):
            total += len(block)
            if cap is not None and total > cap:
                raise LoadError(
                    f"{str(budget.path)!r}: {what} decompresses past the {cap} bytes its record "
                    "declares (corrupt, or a compression bomb)"
                )
            budget.take(len(block), what)
            if out is not None:
                out.write(block)
    except LoadError:
        raise
    except Exception as exc:  # zstd / lz4 / bz2 errors on corrupt data
        raise LoadError(
            f"{str(budget.path)!r}: {what} is not valid compressed data: {exc}"
        ) from exc
    return total


def _zstd_header_check(head: bytes, budget: Budget, what: str, cap: int | None = None) -> None:
    """Refuse from the zstd frame header alone when it declares too large a content size."""
    zstd = _zstd()
    try:
        size = zstd.get_frame_info(head).decompressed_size
    except Exception:  # not a frame header: the stream decoder will say so
        return
    if size is None:
        return
    if cap is not None and size > cap:
        raise LoadError(
            f"{str(budget.path)!r}: {what}'s zstd frame declares {size} bytes, more than the "
            f"{cap} bytes its record declares (corrupt, or a compression bomb)"
        )
    if size > budget.left:
        raise budget.refuse(what, budget.limit - budget.left + size)


def _opener(kind: str) -> Callable[[BinaryIO], BinaryIO]:
    if kind == "zstd":
        return lambda f: _zstd().ZstdFile(f, "rb")
    if kind == "lz4":
        import lz4.frame

        return lambda f: lz4.frame.LZ4FrameFile(f, "rb")
    if kind == "bz2":
        return lambda f: bz2.BZ2File(f, "rb")
    raise LoadError(f"unsupported compression {kind!r}")


def _check_chunk(data: bytes, kind: str, declared: int, budget: Budget, what: str) -> None:
    """A compressed chunk that ``rosbags`` will decompress whole: within ``declared`` bytes
    and the budget (the budget is spent on its declared size)."""
    if declared > budget.left:
        raise budget.refuse(what, budget.limit - budget.left + declared)
    if kind in ("", "none"):
        budget.take(len(data), what)
        return
    if kind == "zstd":
        _zstd_header_check(data[:18], budget, what, declared)
    probe = Budget(budget.path, budget.left)
    _stream(_opener(kind)(io.BytesIO(data)), probe, what, None, cap=declared)
    budget.take(declared, what)


def _check_mcap(path: Path, budget: Budget) -> None:
    """Every chunk record of an MCAP file, before ``rosbags`` decompresses any."""
    with path.open("rb") as f:
        if f.read(8) != _MCAP_MAGIC:
            return  # rosbags will report what it is
        while True:
            head = f.read(9)
            if len(head) < 9:
                return
            op, length = head[0], struct.unpack("<Q", head[1:])[0]
            if op != 0x06:
                f.seek(length, os.SEEK_CUR)
                continue
            end = f.tell() + length
            fixed = f.read(28)
            if len(fixed) < 28:
                return
            _, _, declared, _ = struct.unpack("<QQQI", fixed)
            (n,) = struct.unpack("<I", f.read(4))
            kind = f.read(min(n, 64)).decode("ascii", "replace")
            (size,) = struct.unpack("<Q", f.read(8))
            if size > end - f.tell():
                return  # truncated: rosbags reports it
            _check_chunk(f.read(size), kind, declared, budget, f"MCAP chunk in {path.name}")
            f.seek(end)


def _check_ros1(path: Path, budget: Budget) -> None:
    """Every chunk record of a ROS 1 bag (bz2 / lz4), before ``rosbags`` decompresses any."""
    with path.open("rb") as f:
        if f.read(len(_ROS1_MAGIC)) != _ROS1_MAGIC:
            return
        while True:
            raw = f.read(4)
            if len(raw) < 4:
                return
            (hlen,) = struct.unpack("<I", raw)
            header = f.read(hlen)
            fields: dict[bytes, bytes] = {}
            i = 0
            while i + 4 <= len(header):
                (flen,) = struct.unpack("<I", header[i : i + 4])
                name, _, value = header[i + 4 : i + 4 + flen].partition(b"=")
                fields[name] = value
                i += 4 + flen
            raw = f.read(4)
            if len(raw) < 4:
                return
            (dlen,) = struct.unpack("<I", raw)
            if fields.get(b"op") != b"\x05":
                f.seek(dlen, os.SEEK_CUR)
                continue
            kind = fields.get(b"compression", b"none").decode("ascii", "replace")
            declared = struct.unpack("<I", fields.get(b"size", b"\0\0\0\0")[:4].ljust(4, b"\0"))[0]
            _check_chunk(f.read(dlen), kind, declared, budget, f"chunk in {path.name}")


def _message_decoder(budget: Budget) -> Callable[[bytes], bytes]:
    zstd = _zstd()

    def decode(data: bytes) -> bytes:
        _zstd_header_check(data[:18], budget, "a message")
        out = io.BytesIO()
        _stream(zstd.ZstdFile(io.BytesIO(data), "rb"), budget, "a message", out)
        return out.getvalue()

    return decode


def _identity(data: bytes) -> bytes:
    return data


@contextlib.contextmanager
def bounded_bag(
    path: Path, max_bytes: int = MAX_LOG_BYTES
) -> Iterator[tuple[Path, Callable[[bytes], bytes]]]:
    """Check (and, for ROS 2 file / message compression, take over) a bag's decompression.

    Yields ``(bag to open with rosbags, decoder for each message's raw bytes)``.

    Raises:
        LoadError: a part decompresses past ``max_bytes`` in all (naming the file, the limit,
            ``MAX_LOG_BYTES`` and ``max_bytes``), or past the size its record declares.
    """
    budget = Budget(path, max_bytes)
    if path.is_file():  # ROS 1
        _check_ros1(path, budget)
        yield path, _identity
        return
    meta_doc = load_yaml(path / "metadata.yaml", "bag metadata", _METADATA_BYTES)
    info = meta_doc.get("rosbag2_bagfile_information") if isinstance(meta_doc, dict) else None
    if not isinstance(info, dict):
        yield path, _identity  # rosbags reports the bad metadata
        return
    mode = str(info.get("compression_mode") or "").lower()
    mode = "" if mode == "none" else mode
    fmt = str(info.get("compression_format") or "")
    names = [Path(str(x)).name for x in info.get("relative_file_paths") or []]
    mcap = info.get("storage_identifier") == "mcap"
    if not mode:
        if mcap:
            for name in names:
                if (path / name).is_file():
                    _check_mcap(path / name, budget)
        yield path, _identity
        return
    if fmt != "zstd":
        raise LoadError(f"{str(path)!r}: compression format {fmt!r} is not supported (zstd only)")
    with tempfile.TemporaryDirectory(prefix="rx150-bag-") as tmp:
        view = Path(tmp)
        stored = []
        for name in names:
            src = path / name
            if not src.is_file():
                raise LoadError(f"{str(path)!r}: storage file {name!r} is missing")
            if mode == "file":
                dst = view / Path(name).stem  # bag_0.db3.zstd -> bag_0.db3
                with src.open("rb") as f:
                    _zstd_header_check(f.read(18), budget, name)
                # Counted first, written only if it fits: a bomb leaves nothing in the temp folder.
                with src.open("rb") as f:
                    _stream(_zstd().ZstdFile(f, "rb"), Budget(path, budget.left), name, None)
                with src.open("rb") as f, dst.open("wb") as out:
                    _stream(_zstd().ZstdFile(f, "rb"), budget, name, out)
            else:
                dst = view / name
                dst.symlink_to(src.resolve())
            if mcap:
                _check_mcap(dst, budget)
            stored.append(dst.name)
        info = dict(info, compression_mode="", compression_format="", relative_file_paths=stored)
        if isinstance(info.get("files"), list):
            info["files"] = [
                dict(e, path=n) if isinstance(e, dict) else e
                for e, n in zip(info["files"], stored, strict=False)
            ]
        text = yaml.safe_dump({**meta_doc, "rosbag2_bagfile_information": info})
        (view / "metadata.yaml").write_text(text)
        yield view, (_message_decoder(budget) if mode == "message" else _identity)
