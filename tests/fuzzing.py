"""Property-based fuzzing of what users hand us: the harness and the Hypothesis strategies, shared by
the suite (tests/test_fuzz.py, a fixed example budget) and the long campaign
(benchmarks/fuzz_campaign.py).

Every case runs the real command line (``fuzzyslip.cli.main``) in a forked child process, in a
fresh working folder, with a wall-clock limit: a crash inside a native library, a hang or a
write outside the case's folder is seen, and no case disturbs the next. :func:`check_answer` is the
property: exit 0, 2, 3 or 4; no traceback and no internal error; a failure is one ``error:`` line
that names the file.
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import struct
import tempfile
import time
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

ALLOWED_EXITS = (0, 2, 3, 4)
CASE_TIMEOUT_S = 60.0


@dataclass
class Answer:
    code: int | None  # None: killed by a signal or the time limit
    stdout: str
    stderr: str
    signal: int | None = None
    timed_out: bool = False
    wall_s: float = 0.0


def run_isolated(argv, cwd: Path, timeout: float = CASE_TIMEOUT_S) -> Answer:
    """``fuzzyslip ARGV`` (or, for ``argv`` a callable, its call, which returns the exit code)
    in a forked child whose working folder is ``cwd``: its exit code, output and how it ended."""
    out = tempfile.TemporaryFile()
    err = tempfile.TemporaryFile()
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child: nothing of the parent's test machinery runs here
        code = 1
        try:
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            os.chdir(cwd)
            import sys

            sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", closefd=False), write_through=True)
            sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", closefd=False), write_through=True)
            if callable(argv):
                code = argv()
            else:
                from fuzzyslip.cli import main

                code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's own exits
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException:  # noqa: BLE001 - the property reports it: main should have
            import traceback

            traceback.print_exc()
            code = 1
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code if isinstance(code, int) else 1)
    deadline = start + timeout
    status = None
    while status is None:
        done, status_code = os.waitpid(pid, os.WNOHANG)
        if done:
            status = status_code
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return Answer(None, _read(out), _read(err), signal.SIGKILL, True, time.monotonic() - start)
        time.sleep(0.005)
    wall = time.monotonic() - start
    if os.WIFSIGNALED(status):
        return Answer(None, _read(out), _read(err), os.WTERMSIG(status), False, wall)
    return Answer(os.WEXITSTATUS(status), _read(out), _read(err), None, False, wall)


def _read(handle) -> str:
    handle.seek(0)
    text = handle.read().decode("utf-8", "replace")
    handle.close()
    return text


def check_answer(answer: Answer, names: tuple[str, ...], case: str) -> None:
    """The property every command keeps, whatever the bytes: exit 0, 2, 3 or 4; no traceback,
    no internal error, no crash, no hang; a failure says so in one ``error:`` (or ``stopped:``)
    line naming one of ``names`` (the file handed in, or what in it is wrong)."""
    where = f"{case}: exit {answer.code}, stderr: {answer.stderr[-1500:]!r}"
    assert not answer.timed_out, f"hang (killed after the time limit): {where}"
    assert answer.signal is None, f"killed by signal {answer.signal}: {where}"
    assert answer.code in ALLOWED_EXITS, where
    assert "Traceback" not in answer.stderr and "internal error" not in answer.stderr, where
    if answer.code != 0:
        last = answer.stderr.rstrip("\n").split("\n")[-1]
        assert last.startswith(("error: ", "stopped: ")), where
        assert sum(line.startswith("error: ") for line in answer.stderr.splitlines()) == 1, where
        assert any(name in last for name in names), f"the error names none of {names}: {where}"


def files_below(folder: Path) -> set[Path]:
    return {p.relative_to(folder) for p in folder.rglob("*")}


def fresh_case(root: Path) -> tuple[Path, Path]:
    """An empty working folder for one case and, beside it, a folder nothing may write into."""
    if root.exists():
        shutil.rmtree(root)
    work, outside = root / "work", root / "outside"
    work.mkdir(parents=True)
    outside.mkdir()
    return work, outside


def run_case(root: Path, argv, inputs: dict, names: tuple, case: str, cwd: Path | None = None) -> Answer:
    """Write ``inputs`` (name -> bytes) into a fresh working folder, run ``fuzzyslip ARGV`` there
    (or in ``cwd``), check the answer and that nothing appeared outside ``out/`` but the inputs;
    an AssertionError says what failed."""
    work, outside = fresh_case(root)
    for name, data in inputs.items():
        (work / name).write_bytes(data)
    answer = run_isolated(argv, cwd or work)
    check_answer(answer, names, case)
    assert not any(outside.iterdir()), f"{case}: wrote outside its folder: {list(outside.iterdir())}"
    stray = {p for p in files_below(work) if p.parts[0] not in ("out", *inputs)}
    assert not stray, f"{case}: wrote {sorted(map(str, stray))} outside out/"
    return answer


# ------------------------------------------------------------------------------------- logs
@dataclass(frozen=True)
class LogLayout:
    """Where a log's chunk records are (``(offset, length)`` of each record), for aimed damage."""

    chunks: tuple[tuple[int, int], ...]


def log_layout(data: bytes) -> LogLayout:
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    return LogLayout(tuple((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes))


@st.composite
def damaged_logs(draw, data: bytes, layout: LogLayout) -> bytes:
    """``data`` damaged one of the ways a disk, a copy or a hand does: bit flips, a truncation,
    a range zeroed, a range copied over another, a range repeated, a chunk's CRC or lengths changed."""
    size = len(data)
    kind = draw(st.sampled_from(("flip", "truncate", "zero", "splice", "repeat", "crc", "length", "several")))
    out = bytearray(data)
    position = st.integers(0, size - 1)
    if kind in ("flip", "several"):
        for _ in range(draw(st.integers(1, 24))):
            at = draw(position)
            out[at] ^= 1 << draw(st.integers(0, 7))
        if kind == "flip":
            return bytes(out)
    if kind in ("truncate", "several"):
        out = out[: draw(st.integers(0, len(out)))]
        if kind == "truncate":
            return bytes(out)
    if kind == "zero":
        a = draw(position)
        b = min(size, a + draw(st.integers(1, 4096)))
        out[a:b] = bytes(b - a)
    elif kind == "splice":
        a, b = draw(position), draw(position)
        n = draw(st.integers(1, 2048))
        out[b : b + n] = data[a : a + n]
        out = out[:size] if draw(st.booleans()) else out
    elif kind == "repeat":
        a = draw(position)
        n = draw(st.integers(1, 8192))
        out[a:a] = data[a : a + n]
    elif kind in ("crc", "length") and layout.chunks:
        offset, _ = draw(st.sampled_from(layout.chunks))
        # a chunk record: opcode, u64 length, then u64 start, u64 end, u64 uncompressed size, u32 CRC
        field = {
            "crc": (offset + 9 + 24, "<I"),
            "length": draw(st.sampled_from(((offset + 1, "<Q"), (offset + 25, "<Q")))),
        }[kind]
        at, fmt = field
        value = draw(st.one_of(st.integers(0, 2**32 - 1), st.sampled_from((0, 1, 2**31, 2**63 - 1, 2**64 - 1))))
        out[at : at + struct.calcsize(fmt)] = struct.pack(fmt, value % (2 ** (8 * struct.calcsize(fmt))))
    return bytes(out)


# --------------------------------------------------------------------------- text files
TOML_VALUES = st.one_of(
    st.integers(-(10**30), 10**30).map(str),
    st.sampled_from(
        (
            "1e308",
            "-1e308",
            "1e999",
            "nan",
            "inf",
            "-inf",
            "0",
            "-1",
            "true",
            "false",
            '""',
            '"ü∞\\u0000"',
            "[]",
            "{}",
            "[1, 2, 3]",
            "{ x = 1 }",
            '"../../etc/passwd"',
            '"/dev/zero"',
            "1979-05-27",
            '"a" "b"',
            "=",
            "[[x]]",
        )
    ),
    st.text(max_size=12).map(lambda s: '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'),
)


@st.composite
def mutated_text(draw, text: str) -> bytes:
    """A text file (TOML) mutated the ways an edit goes wrong: a value of another type or size, a
    line deleted, repeated or moved, a key misspelt, garbage bytes, unicode, a truncation."""
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(("value", "value", "value", "delete", "repeat", "move", "key", "garbage", "cut")))
        line = lines[i]
        if kind == "value" and "=" in line:
            key = line.split("=", 1)[0]
            lines[i] = f"{key}= {draw(TOML_VALUES)}"
        elif kind == "delete":
            del lines[i]
        elif kind == "repeat":
            lines.insert(i, line)
        elif kind == "move":
            lines.insert(draw(st.integers(0, len(lines) - 1)), lines.pop(i))
        elif kind == "key" and "=" in line:
            key, rest = line.split("=", 1)
            k = draw(st.integers(0, max(0, len(key.strip()) - 1)))
            stripped = key.strip()
            lines[i] = (
                stripped[:k] + draw(st.sampled_from(("", "x", "_", "é", ".", " "))) + stripped[k + 1 :] + " =" + rest
            )
        elif kind == "garbage":
            lines[i] = line + draw(st.text(max_size=20))
        elif kind == "cut":
            lines = lines[:i]
    data = "\n".join(lines).encode("utf-8", "surrogatepass")
    if draw(st.integers(0, 9)) == 0:
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=16)) + data[at:]
    return data


# ------------------------------------------------------------------------------ archives
BILLION_LAUGHS = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lollollollollollollollollollol">'
    + "".join(f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">' for i in range(1, 10))
    + "]>\n"
)
EXTERNAL_ENTITY = (
    '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY secret SYSTEM "file:///etc/hostname">'
    '<!ENTITY remote SYSTEM "http://127.0.0.1:9/dtd">]>\n'
)
ARCHIVE_HARMS = (
    "traversal",
    "absolute",
    "symlink",
    "duplicate",
    "bomb",
    "declared-size",
    "entity-bomb",
    "external-entity",
    "garbage-xml",
    "garbage-binary",
    "missing-binary",
    "wrong-architecture",
    "lying-variables",
    "not-a-zip",
    "empty-zip",
)


def _members(data: bytes) -> list[tuple[zipfile.ZipInfo, bytes]]:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return [(info, archive.read(info)) for info in archive.infolist()]


def _zip(members) -> bytes:
    buffer = io.BytesIO()
    with warnings.catch_warnings(), zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        warnings.simplefilter("ignore", UserWarning)  # a duplicate name is the harm, not an accident
        for info, content in members:  # info: a ZipInfo or a member name
            archive.writestr(info, content)
    return buffer.getvalue()


_BOMB_MEMBER: dict = {}


def bomb_member(size: int = 600 * 1024 * 1024) -> tuple[bytes, int]:
    """A deflate stream of ``size`` zero bytes (about 0.6 MB for 600 MB) and their CRC, made once."""
    if size not in _BOMB_MEMBER:
        compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
        block = bytes(16 * 1024 * 1024)
        parts, crc = [], 0
        for _ in range(size // len(block)):
            parts.append(compressor.compress(block))
            crc = zlib.crc32(block, crc)
        parts.append(compressor.flush())
        _BOMB_MEMBER[size] = (b"".join(parts), crc)
    return _BOMB_MEMBER[size]


def _raw_deflated_zip(name: str, deflated: bytes, crc: int, size: int, others) -> bytes:
    """A zip whose member ``name`` is the raw deflate stream ``deflated`` of ``size`` bytes with
    CRC ``crc``, beside ``others``: zipfile cannot write such a member itself."""
    buffer = io.BytesIO(_zip(others))
    with zipfile.ZipFile(buffer, "a") as archive:
        info = zipfile.ZipInfo(name)
        info.compress_type = zipfile.ZIP_DEFLATED
        info.file_size, info.compress_size, info.CRC = size, len(deflated), crc
        # write the local header and the stream by hand, then let zipfile write the directory
        archive.fp.seek(archive.start_dir)
        info.header_offset = archive.fp.tell()
        archive.fp.write(info.FileHeader(zip64=size > zipfile.ZIP64_LIMIT))
        archive.fp.write(deflated)
        archive.start_dir = archive.fp.tell()
        archive.filelist.append(info)
        archive.NameToInfo[name] = info
        archive._didModify = True
    return buffer.getvalue()


@st.composite
def hostile_archives(draw, data: bytes, description: str, binary_dir: str = "binaries/linux64/") -> bytes:
    """An FMU or SSP archive (``data``) made hostile one way: members outside the folder, links,
    duplicates, decompression bombs, XML with entity expansion or external entities, a garbage,
    missing or foreign binary, a model description that lies about its variables."""
    harm = draw(st.sampled_from(ARCHIVE_HARMS))
    members = _members(data)
    names = [info.filename for info, _ in members]
    xml_index = names.index(description)
    if harm == "traversal":
        target = draw(
            st.sampled_from(("../outside/evil.txt", "resources/../../outside/evil.txt", "a/../../../outside/x"))
        )
        return _zip(members + [(target, b"evil")])
    if harm == "absolute":
        return _zip(members + [(f"/tmp/fuzzyslip_evil_{draw(st.integers(0, 10**6))}", b"evil")])
    if harm == "symlink":
        info = zipfile.ZipInfo(draw(st.sampled_from(("resources/link", binary_dir + "link.so", "link"))))
        info.external_attr = (0o120777 << 16) | 0x20
        info.create_system = 3
        return _zip(members + [(info, draw(st.sampled_from((b"/etc/passwd", b"../../outside", b"/"))))])
    if harm == "duplicate":
        return _zip(members + [(description, draw(st.sampled_from((b"<x/>", members[xml_index][1][:200]))))])
    if harm == "bomb":
        others = [(info, content) for info, content in members if info.filename != "resources/bomb.bin"]
        return _raw_deflated_zip("resources/bomb.bin", *bomb_member(), 600 * 1024 * 1024, others)
    if harm == "declared-size":
        return _lie_about_size(
            _zip(members), draw(st.integers(0, len(members) - 1)), draw(st.integers(2**20, 2**32 - 1))
        )
    xml = members[xml_index][1].decode("utf-8", "replace")
    if harm in ("entity-bomb", "external-entity"):
        body = xml.split("?>", 1)[1] if xml.startswith("<?xml") else xml
        header = BILLION_LAUGHS if harm == "entity-bomb" else EXTERNAL_ENTITY
        entity = "&lol9;" if harm == "entity-bomb" else draw(st.sampled_from(("&secret;", "&remote;")))
        body = body.replace('description="', f'description="{entity}', 1) if 'description="' in body else body
        if entity not in body:  # no description attribute: an element's text
            body = body.replace(">", f">{entity}", 1)
        return _replace(members, description, (header + body).encode())
    if harm == "garbage-xml":
        cut = draw(st.integers(0, len(xml)))
        return _replace(members, description, (xml[:cut] + draw(st.text(max_size=40)) + xml[cut + 1 :]).encode())
    binaries = [n for n in names if n.startswith(binary_dir) and n.endswith((".so", ".fmu"))]
    if harm == "garbage-binary" and binaries:
        return _replace(members, binaries[0], draw(st.binary(min_size=0, max_size=4096)))
    if harm == "missing-binary" and binaries:
        return _zip([(i, c) for i, c in members if i.filename != binaries[0]])
    if harm == "wrong-architecture" and binaries:
        content = bytearray(dict((i.filename, c) for i, c in members)[binaries[0]])
        if content[:4] == b"\x7fELF":
            content[18:20] = struct.pack("<H", draw(st.sampled_from((0xB7, 0x28, 0x03))))  # aarch64, arm, i386
        return _replace(members, binaries[0], bytes(content))
    if harm == "lying-variables":
        import re

        references = re.findall(r'valueReference="(\d+)"', xml)
        lie = draw(st.sampled_from(("reference", "causality", "type", "drop")))
        if lie == "reference" and references:
            old = draw(st.sampled_from(references))
            new = str(draw(st.sampled_from((9999, 2**31 - 1, 4294967295, 0))))
            xml = xml.replace(f'valueReference="{old}"', f'valueReference="{new}"', 1)
        elif lie == "causality":
            xml = xml.replace('causality="output"', 'causality="input"', 1)
        elif lie == "type":
            xml = xml.replace("<Real", "<Integer", 1).replace("<Float64", "<Int32", 1)
        else:
            xml = re.sub(r"<ScalarVariable\b.*?</ScalarVariable>", "", xml, count=1, flags=re.S)
        return _replace(members, description, xml.encode())
    if harm == "not-a-zip":
        return draw(st.binary(min_size=0, max_size=256))
    return _zip([])


def _replace(members, name: str, content: bytes) -> bytes:
    return _zip([(info, content if info.filename == name else old) for info, old in members])


def _lie_about_size(data: bytes, index: int, size: int) -> bytes:
    """The archive with member ``index``'s declared uncompressed size in the central directory
    set to ``size``."""
    out = bytearray(data)
    at, seen = 0, -1
    while True:
        at = out.find(b"PK\x01\x02", at)
        if at < 0:
            return bytes(out)
        seen += 1
        if seen == index:
            out[at + 24 : at + 28] = struct.pack("<I", size)
            return bytes(out)
        at += 4
