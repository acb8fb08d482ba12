"""A damaged log is read as far as it can be, never with a traceback: every damaged part is
named (record or chunk, byte offset) and what it cost; the CRCs trot writes are checked;
recovery keeps every message it can read; a recovered log still says it was cut short; and
replay compares the part a log has."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trotcli.cli import main
from trotcli.log import read_log, recover
from trotcli.log.scan import Scanner
from trotcli.log.schemas import TOPIC_TICK

ROOT = Path(__file__).resolve().parents[1]
MISSION = "kind: velocity\nsegments:\n  - {name: go, duration: 1.5, vx: 0.2, ramp: 0.5}\n"
STATUSES = {"done", "fell", "aborted", "tripped", "incomplete"}  # docs/analysis-json.md


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    """A real run's log (4.5 s of robot time: start-up and a 1.5 s script)."""
    d = tmp_path_factory.mktemp("corrupt")
    (d / "m.yaml").write_text(MISSION)
    r = subprocess.run(
        [sys.executable, "-m", "trotcli", "run", "-q", str(d / "m.yaml"), "--out", str(d)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    return next(d.glob("*.mcap"))


def records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of every top-level record up to the footer."""
    pos = 17 + struct.unpack_from("<Q", data, 9)[0]
    out = []
    while pos + 9 <= len(data):
        op, n = struct.unpack_from("<BQ", data, pos)
        out.append((pos, op, n))
        if op == 0x02:
            break
        pos += 9 + n
    return out


def flipped(data: bytes, offset: int, bit: int, path: Path, keep: int | None = None) -> Path:
    b = bytearray(data[:keep])
    b[offset] ^= 1 << bit
    path.write_bytes(bytes(b))
    return path


def cli(*args: str):
    r = CliRunner().invoke(main, list(args))
    # SystemExit is how a verb gives its exit code; anything else escaped as a traceback
    assert r.exception is None or isinstance(r.exception, SystemExit), (
        args,
        repr(r.exception),
    )
    assert r.exit_code in (0, 1, 2), (args, r.exit_code, r.output)
    assert "Traceback" not in r.output
    if r.exit_code == 2:
        errors = [ln for ln in r.stderr.splitlines() if ln.startswith("trot: error:")]
        assert len(errors) == 1 and len(r.stderr.splitlines()) == 1, r.stderr
    return r


def test_the_known_channel_set_is_what_the_writer_writes(run_log):
    from trotcli.log import known

    seen = {"schemas": {}, "channels": {}}
    for rec in Scanner(run_log):
        kind = type(rec).__name__.lower() + "s"
        if kind in seen:
            seen[kind][rec.id] = rec
    want_s = {i: s for i, s in known.trot_schemas().items() if i not in known.OPTIONAL[0]}
    want_c = {i: c for i, c in known.trot_channels().items() if i not in known.OPTIONAL[1]}
    assert seen["schemas"] == want_s
    assert seen["channels"] == want_c


def test_the_known_channel_set_covers_a_run_with_an_estimate(tmp_path):
    """The estimator's /estimate channel, registered at the first estimate, has the id the
    known set gives it, so a damaged record of it is rebuilt too."""
    from trotcli.log import known

    m = tmp_path / "m.yaml"
    m.write_text("kind: velocity\nsim: {estimated_state: kf}\nsegments:\n  - {duration: 0.2}\n")
    r = CliRunner().invoke(main, ["run", str(m), "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code == 0, r.output
    (log,) = (tmp_path / "o").glob("*.mcap")
    seen = {"schemas": {}, "channels": {}}
    for rec in Scanner(log):
        kind = type(rec).__name__.lower() + "s"
        if kind in seen:
            seen[kind][rec.id] = rec
    assert seen["schemas"] == known.trot_schemas()
    assert seen["channels"] == known.trot_channels()


def test_flipped_bits_anywhere_never_crash_analyze_or_recover(run_log, tmp_path):
    data = run_log.read_bytes()
    recs = records(data)
    # every record's header and first bytes (most of them are small: schemas, channels,
    # attachments, indexes), and offsets spread over the whole file (mostly chunk data)
    offsets = sorted(
        {p + k for p, _, _ in recs[:24] for k in (0, 1, 12)}
        | set(np.linspace(0, len(data) - 1, 40).astype(int).tolist())
    )
    full = read_log(run_log)
    silent = 0
    for i, off in enumerate(offsets):
        for keep in (None, int(len(data) * 0.7)):  # a complete log, and one cut short
            if keep is not None and (off >= keep or i % 3):
                continue
            bad = flipped(data, off, i % 8, tmp_path / "bad.mcap", keep)
            r = cli("analyze", str(bad), "--json", str(tmp_path / "a.json"))
            if r.exit_code == 0:
                doc = json.loads((tmp_path / "a.json").read_text())["logs"][0]
                assert doc["metrics"]["status"] in STATUSES
                silent += not doc.get("problems") and keep is None
            r = cli("recover", str(bad), "-o", str(tmp_path / "rec.mcap"))
            if r.exit_code != 2:
                assert "the source was complete" not in r.stdout or not r.stderr
                if i % 4 == 0:
                    cli("analyze", str(tmp_path / "rec.mcap"))
    # flips that nothing can notice (no CRC covers them) are only in index records
    assert silent < len(offsets) // 4
    assert len(full.ticks) > 0


def chunk_data_range(data: bytes, which: int) -> tuple[int, int, int]:
    """(record offset, first and last byte) of chunk number ``which``'s compressed data."""
    chunks = [(p, n) for p, op, n in records(data) if op == 0x06]
    p, n = chunks[which]
    body = p + 9
    (clen,) = struct.unpack_from("<I", data, body + 28)
    start = body + 32 + clen + 8
    return p, start, p + 9 + n - 1


def test_one_flipped_bit_in_a_compressed_chunk_is_reported(run_log, tmp_path):
    data = run_log.read_bytes()
    whole = read_log(run_log)
    at, first, last = chunk_data_range(data, 2)
    kinds = set()
    for k, off in enumerate(np.linspace(first, last, 12).astype(int)):
        bad = flipped(data, int(off), k % 8, tmp_path / "bad.mcap")
        d = read_log(bad)
        lines = [p for p in d.problems if p.startswith(f"chunk at byte {at}:")]
        assert lines, (off, d.problems)
        kinds.add("crc" if "CRC mismatch" in lines[0] else "zstd")
        assert len(d.ticks) < len(whole.ticks)  # none of the chunk's ticks is used
        assert set(d.ticks.t) <= set(whole.ticks.t)
    assert "crc" in kinds  # the bit decompressed to another value: only the CRC tells
    bad = flipped(data, first + (last - first) // 2, 2, tmp_path / "bad.mcap")
    r = cli("analyze", str(bad), "--json", str(tmp_path / "a.json"))
    assert r.exit_code == 0
    assert f"trot: warning: {bad}: chunk at byte {at}:" in r.stderr
    assert "damaged" in r.stdout
    assert json.loads((tmp_path / "a.json").read_text())["logs"][0]["problems"]
    r = cli("recover", str(bad), "-o", str(tmp_path / "rec.mcap"))
    assert r.exit_code == 1 and "complete" not in r.stdout and f"chunk at byte {at}" in r.stderr
    rec = read_log(tmp_path / "rec.mcap")  # the copy says what its source lost
    # the chunk, and the data section's CRC over it
    assert rec.recovery["damaged_parts"] == "2" and rec.corrupt
    assert any("data section" in p.lower() for p in read_log(bad).problems), read_log(bad).problems


def test_absurd_lengths_are_refused_before_anything_is_allocated(run_log, tmp_path):
    data = bytearray(run_log.read_bytes())
    at, _, _ = chunk_data_range(bytes(data), 1)
    struct.pack_into("<Q", data, at + 9 + 16, 3475159202047999920)  # uncompressed size
    (tmp_path / "huge.mcap").write_bytes(bytes(data))
    d = read_log(tmp_path / "huge.mcap")
    assert any(p.startswith(f"chunk at byte {at}: claims 3475159202047999920") for p in d.problems)
    data = bytearray(run_log.read_bytes())
    struct.pack_into("<Q", data, at + 1, 1 << 60)  # the chunk record's own length
    (tmp_path / "long.mcap").write_bytes(bytes(data))
    d = read_log(tmp_path / "long.mcap")
    assert any(p.startswith(f"CHUNK record at byte {at}") for p in d.problems)
    assert len(d.ticks) > 0 and not d.truncated  # the walk went on after it


def channel_record(data: bytes, topic: str) -> int:
    for p, op, _ in records(data):
        if op == 0x04 and topic.encode() in data[p : p + 60]:
            return p
    raise AssertionError(topic)


@pytest.mark.parametrize("fraction", [1.0, 0.7])
def test_recover_keeps_the_messages_of_a_corrupted_channel_record(run_log, tmp_path, fraction):
    data = run_log.read_bytes()
    keep = int(len(data) * fraction)
    (tmp_path / "src.mcap").write_bytes(data[:keep])
    intact = recover(tmp_path / "src.mcap", tmp_path / "intact.mcap")
    p = channel_record(data, TOPIC_TICK)
    for rel, what in ((9 + 2 + 2 + 4 + 1, "a byte of the topic"), (1, "the length")):
        bad = flipped(data, p + rel, 7, tmp_path / "bad.mcap", keep)
        r = cli("recover", str(bad), "-o", str(tmp_path / "rec.mcap"))
        assert r.exit_code == 1, (what, r.output)
        assert f"at byte {p}" in r.stderr, what  # the damaged record is named
        got = read_log(tmp_path / "rec.mcap")
        assert got.recovery["lost_messages"] == "0", what
        want = read_log(tmp_path / "intact.mcap")
        assert len(got.ticks) == len(want.ticks) == len(read_log(bad).ticks) > 0, what
        np.testing.assert_array_equal(got.ticks.q, want.ticks.q)
        assert f"{intact.messages} messages" in r.stdout, what


def test_a_recovered_log_says_it_was_cut_short_and_how_it_ended(run_log, tmp_path):
    data = run_log.read_bytes()
    short = tmp_path / "short.mcap"
    short.write_bytes(data[: int(len(data) * 0.85)])
    rec = cli("recover", str(short), "-o", str(tmp_path / "rec.mcap"))
    assert rec.exit_code == 0
    for log in (short, tmp_path / "rec.mcap"):
        r = cli("analyze", str(log), "--json", str(tmp_path / "a.json"))
        assert r.exit_code == 0
        doc = json.loads((tmp_path / "a.json").read_text())["logs"][0]
        assert doc["metrics"]["status"] == "incomplete"  # no end event: not "unknown"
        assert doc["cut_short"] is True and doc["problems"] == []
        assert "cut short" in r.stdout or "truncated" in r.stdout
    d = read_log(tmp_path / "rec.mcap")
    assert d.cut_short and not d.truncated and d.cut_at == pytest.approx(read_log(short).cut_at)
    assert d.events[-1].kind == "cut_short"
    assert "cut short at byte" in rec.stdout


def test_replay_of_a_cut_short_log_compares_the_ticks_it_has(run_log, tmp_path):
    data = run_log.read_bytes()
    short = tmp_path / "short.mcap"
    short.write_bytes(data[: int(len(data) * 0.7)])
    n = len(read_log(short).ticks)
    r = cli("replay", str(short), "--out", str(tmp_path / "replay"))
    assert r.exit_code == 0, r.output
    assert f"reproduced exactly: {n} ticks" in r.stdout and "cut short" in r.stdout


def test_replay_of_a_damaged_log_compares_the_ticks_around_the_gap(run_log, tmp_path):
    data = run_log.read_bytes()
    _, first, last = chunk_data_range(data, 2)
    bad = flipped(data, (first + last) // 2, 3, tmp_path / "bad.mcap")
    d = read_log(bad)
    assert d.corrupt and 0 < len(d.ticks) < len(read_log(run_log).ticks)
    r = cli("replay", str(bad), "--out", str(tmp_path / "replay"))
    assert r.exit_code == 0, r.output
    assert f"reproduced exactly: {len(d.ticks)} ticks" in r.stdout and "damaged" in r.stdout
    assert "trot: warning:" in r.stderr
