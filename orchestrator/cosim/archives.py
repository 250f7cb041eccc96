"""What we read from zip archives a user hands us (FMUs, SSP archives), read defensively.

An archive is a zip whose members could lie: names that point outside the extraction folder
(``../``, absolute paths), symbolic links, a name twice, sizes that decompress to gigabytes
(a zip bomb), XML that expands entities (billion laughs) or pulls in files and URLs (external
entities). :func:`open_archive` refuses what cannot be read, :func:`safe_extract` what would land
outside its folder or past :data:`MAX_EXTRACTED_BYTES` (the sizes the archive declares are
checked first, and the bytes really written are counted, since a declared size can lie), and
:func:`checked_xml` parses a member with entity expansion, DTDs and the network off: a
document that declares a DTD is refused (FMI's and SSP's XML have none), a parser limit hit is
an input error naming the file. Every refusal is one :class:`FuzzyslipError` line naming the
archive and the member.
"""

from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path, PurePosixPath

from .errors import FuzzyslipError

# An archive's members may decompress to at most this much in all (FUZZYSLIP_MAX_EXTRACT_MB):
# FMUs and SSP archives of real systems are megabytes; a bomb stops here, before the disk fills.
MAX_EXTRACTED_BYTES = int(float(os.environ.get("FUZZYSLIP_MAX_EXTRACT_MB", "512")) * 1024 * 1024)
# an XML member read into memory for parsing may be at most this large
MAX_XML_BYTES = 64 * 1024 * 1024
_COPY_BLOCK = 1024 * 1024


def open_archive(path: Path, member: str, kind: str) -> zipfile.ZipFile:
    """The zip archive at ``path`` (an FMU or SSP, named by ``kind``) that holds ``member``."""
    path = Path(path)
    if not path.exists():
        raise FuzzyslipError(f"{path}: {kind} file not found")
    if path.is_dir():
        raise FuzzyslipError(f"{path}: is a folder, not an {kind}")
    if not path.is_file():  # a device (/dev/zero would be read forever), a pipe, a socket
        raise FuzzyslipError(f"{path}: not a regular file, so not an {kind}")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
        raise FuzzyslipError(f"{path}: not an {kind} (not a readable zip archive: {_reason(exc)})") from None
    names = archive.namelist()
    if member not in names:
        archive.close()
        raise FuzzyslipError(f"{path}: not an {kind} (no {member} in the archive)")
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        archive.close()
        raise FuzzyslipError(
            f"{path}: the archive holds '{duplicates[0]}' more than once (which one counts is not defined)"
        )
    return archive


def read_member(archive: zipfile.ZipFile, path: Path, member: str, limit: int = MAX_XML_BYTES) -> bytes:
    """The bytes of ``member``, at most ``limit`` of them, or a one-line error naming it."""
    info = archive.getinfo(member)
    if info.file_size > limit:
        raise FuzzyslipError(f"{path}: {member} declares {info.file_size} bytes, more than the {limit} read")
    try:
        with archive.open(info) as handle:
            data = handle.read(limit + 1)
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError, NotImplementedError, ValueError) as exc:
        raise FuzzyslipError(f"{path}: {member} does not decompress ({_reason(exc)})") from None
    if len(data) > limit:
        raise FuzzyslipError(f"{path}: {member} holds more than the {limit} bytes read")
    return data


def checked_xml(archive: zipfile.ZipFile, path: Path, member: str):
    """``member`` parsed as XML without entity expansion, DTDs or network access (lxml), its root
    element; a document that declares a DTD, or that does not parse, is refused naming the file."""
    from lxml import etree

    data = read_member(archive, path, member)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise FuzzyslipError(f"{path}: {member} is not well-formed XML ({_reason(exc)})") from None
    except ValueError as exc:  # lxml refuses some encodings and null bytes this way
        raise FuzzyslipError(f"{path}: {member} is not readable XML ({_reason(exc)})") from None
    if root.getroottree().docinfo.internalDTD is not None or b"<!DOCTYPE" in data[:4096]:
        raise FuzzyslipError(
            f"{path}: {member} declares a DTD (entities), which FMI and SSP documents do not use: refused"
        )
    return root


def safe_extract(path: Path, target: Path) -> Path:
    """Extract the archive ``path`` into ``target``; refuse members that would land outside it, links,
    and archives that would decompress past :data:`MAX_EXTRACTED_BYTES` (declared or written)."""
    path = Path(path)
    if not path.is_file():
        raise FuzzyslipError(f"{path}: not a regular file, so not an archive to extract")
    target.mkdir(parents=True, exist_ok=True)
    root = target.resolve()
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
        raise FuzzyslipError(f"{path}: not a readable zip archive ({_reason(exc)})") from None
    with archive:
        members = archive.infolist()
        declared = 0
        for member in members:
            _check_member(path, root, member)
            declared += member.file_size
        if declared > MAX_EXTRACTED_BYTES:
            raise FuzzyslipError(
                f"{path}: its members declare {declared / 2**20:.0f} MiB, more than the "
                f"{MAX_EXTRACTED_BYTES / 2**20:.0f} MiB fuzzyslip extracts (FUZZYSLIP_MAX_EXTRACT_MB): refused"
            )
        written = 0
        for member in members:
            destination = root / member.filename
            if member.is_dir():
                destination.mkdir(parents=True, exist_ok=True)
                continue
            destination.parent.mkdir(parents=True, exist_ok=True)
            try:
                with archive.open(member) as source, open(destination, "wb") as sink:
                    while block := source.read(_COPY_BLOCK):
                        written += len(block)
                        if written > MAX_EXTRACTED_BYTES:  # the declared sizes lied
                            raise FuzzyslipError(
                                f"{path}: {member.filename} decompresses past the "
                                f"{MAX_EXTRACTED_BYTES / 2**20:.0f} MiB fuzzyslip extracts: refused (a zip bomb?)"
                            )
                        sink.write(block)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, ValueError) as exc:
                raise FuzzyslipError(f"{path}: {member.filename} does not decompress ({_reason(exc)})") from None
            except OSError as exc:
                raise FuzzyslipError(f"{path}: cannot extract {member.filename} ({exc.strerror or exc})") from None
    return root


def _check_member(path: Path, root: Path, member: zipfile.ZipInfo) -> None:
    name = PurePosixPath(member.filename)
    destination = (root / name).resolve()
    if name.is_absolute() or ".." in name.parts or os.path.commonpath([root, destination]) != str(root):
        raise FuzzyslipError(
            f"{path}: refused to extract '{member.filename}', which points outside the extraction folder "
            f"(unsafe archive)"
        )
    if stat.S_ISLNK(member.external_attr >> 16):
        raise FuzzyslipError(f"{path}: refused to extract '{member.filename}', a symbolic link (unsafe archive)")


def _reason(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:200]
