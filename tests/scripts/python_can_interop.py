#!/usr/bin/python3
"""Interop between tcss's candump log reader/writer and python-can (Debian's python3-can).

usage: python_can_interop.py CANDUMP_LOG_TOOL WORKDIR

1. tcss -> python-can: candump_log_tool writes a log of every frame kind with tcss's LogWriter
   and prints the frames it wrote; python-can's CanutilsLogReader (and can.LogReader) must read
   the same frames, with the same counts per interface and ID.
2. python-can -> tcss: python-can's CanutilsLogWriter writes a log; tcss's reader
   (candump_log_tool dump) must return the same frames.
3. can-utils: when log2long is installed, its parser (the one canplayer uses) must accept every
   line tcss wrote.
"""

import collections
import json
import os
import shutil
import subprocess
import sys

import can  # python3-can

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run_tool(tool, *args):
    p = subprocess.run([tool, *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def key_of(iface, fid, ext, err):
    # python-can 4.1 does not keep the channel of error frames, so those are counted apart.
    if err:
        return ("*", "ERR")
    return (iface, "%08X" % fid if ext else "%03X" % fid)


def tcss_to_python(tool, workdir):
    log = os.path.join(workdir, "tcss.log")
    rc, out, err = run_tool(tool, "write", log)
    check(rc == 0, "candump_log_tool write exited %d: %s" % (rc, err))
    check("log: 0 frames lost" in err, "writer report line missing: %r" % err)
    want = [json.loads(line) for line in out.splitlines() if line.strip()]
    check(len(want) > 100, "expected many frames, got %d" % len(want))

    for reader_name, reader in (
        ("CanutilsLogReader", can.CanutilsLogReader(log)),
        ("LogReader", can.LogReader(log)),
    ):
        got = list(reader)
        check(len(got) == len(want), "%s read %d frames, tcss wrote %d" % (reader_name, len(got), len(want)))
        want_counts = collections.Counter(key_of(w["iface"], w["id"], w["ext"], w["err"]) for w in want)
        got_counts = collections.Counter(
            key_of(m.channel, m.arbitration_id, m.is_extended_id, m.is_error_frame) for m in got
        )
        check(want_counts == got_counts,
              "%s per-ID counts differ:\n  tcss   %s\n  python %s" % (reader_name, sorted(want_counts.items()), sorted(got_counts.items())))
        for k, (w, m) in enumerate(zip(want, got)):
            where = "%s frame %d (%s)" % (reader_name, k, w)
            check(round(m.timestamp * 1e6) == w["t_us"], where + ": timestamp %r" % m.timestamp)
            check(m.is_error_frame == w["err"], where + ": error flag")
            if w["err"]:
                continue  # python-can 4.1 drops the id and data of error frames
            check(m.channel == w["iface"], where + ": channel %r" % m.channel)
            check(m.arbitration_id == w["id"], where + ": id %X" % m.arbitration_id)
            check(m.is_extended_id == w["ext"], where + ": extended")
            check(m.is_remote_frame == w["rtr"], where + ": remote")
            check(m.is_fd == w["fd"], where + ": fd")
            check(m.bitrate_switch == w["brs"], where + ": brs")
            check(m.error_state_indicator == w["esi"], where + ": esi")
            check(m.dlc == w["len"], where + ": dlc %d" % m.dlc)
            if not w["rtr"]:
                check(bytes(m.data).hex().upper() == w["data"], where + ": data %s" % bytes(m.data).hex())

    log2long = shutil.which("log2long")
    if log2long:
        with open(log, "rb") as f:
            p = subprocess.run([log2long], stdin=f, capture_output=True, text=True)
        lines = [l for l in p.stdout.splitlines() if l.strip()]
        check(p.returncode == 0 and len(lines) == len(want),
              "log2long: rc %d, %d lines for %d frames: %s" % (p.returncode, len(lines), len(want), p.stderr))
        for w, l in zip(want, lines):
            fid = ("%08X" % (w["id"] | 0x20000000)) if w["err"] else ("%08X" % w["id"] if w["ext"] else "%03X" % w["id"])
            check(fid in l.split(), "log2long line %r lacks id %s" % (l, fid))
    else:
        print("note: log2long (can-utils) not installed; the can-utils parser check is skipped")
    return len(want)


def python_to_tcss(tool, workdir):
    log = os.path.join(workdir, "python.log")
    t0 = 1700000100.0
    msgs = []

    def add(**kw):
        kw.setdefault("timestamp", t0 + len(msgs) * 0.000125)
        msgs.append(can.Message(**kw))

    for i in range(9):
        add(arbitration_id=0x100 + i, is_extended_id=False, data=bytes(range(i)), channel="vcan0")
    add(arbitration_id=0x18DAF110, is_extended_id=True, data=b"\x01\x02\x03", channel="vcan1")
    add(arbitration_id=0x5, is_extended_id=True, data=b"", channel="vcan1", is_rx=False)
    add(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=3, channel="vcan0")
    for n, (brs, esi) in zip((0, 8, 12, 16, 20, 24, 32, 48, 64), [(False, False), (True, False), (False, True), (True, True)] * 3):
        add(arbitration_id=0x200 + n, is_extended_id=False, is_fd=True, bitrate_switch=brs,
            error_state_indicator=esi, data=bytes((n + k) & 0xFF for k in range(n)), channel="vcan2")
    add(arbitration_id=0x1ABCDE00, is_extended_id=True, is_fd=True, bitrate_switch=True,
        data=bytes(range(64)), channel=2)  # python-can writes int channels as "can<N>"
    add(is_error_frame=True, channel="vcan0")
    add(arbitration_id=0x321, is_extended_id=False, data=b"\xAA", channel="vcan0")

    writer = can.CanutilsLogWriter(log)
    for m in msgs:
        writer.on_message_received(m)
    writer.stop()
    with open(log) as f:
        text = f.read()
    print("python-can wrote, e.g.:", text.splitlines()[0], "|", text.splitlines()[11])

    rc, out, err = run_tool(tool, "dump", log)
    check(rc == 0, "candump_log_tool dump of python-can's log exited %d: %s" % (rc, err))
    lines = [json.loads(l) for l in out.splitlines() if l.strip()]
    stats = lines[-1].get("stats", {}) if lines else {}
    got = [l for l in lines if "stats" not in l]
    check(len(got) == len(msgs), "tcss read %d frames of %d python-can wrote" % (len(got), len(msgs)))
    check(stats.get("skipped", -1) == 0 and stats.get("lines_read") == len(msgs), "stats %s" % stats)
    for k, (m, g) in enumerate(zip(msgs, got)):
        where = "python frame %d (%s) -> %s" % (k, m, g)
        check(g["t_us"] == round(m.timestamp * 1e6), where + ": timestamp")
        check(g["err"] == m.is_error_frame, where + ": error flag")
        check(g["dir"] == ("" if m.is_error_frame else ("R" if m.is_rx else "T")), where + ": direction")
        if m.is_error_frame:
            check(g["id"] == 0x80, where + ": python-can writes error frames as 20000080")
            continue
        want_iface = m.channel if isinstance(m.channel, str) else "can%d" % m.channel
        check(g["iface"] == want_iface, where + ": interface")
        check(g["id"] == m.arbitration_id, where + ": id")
        check(g["ext"] == m.is_extended_id, where + ": extended")
        check(g["rtr"] == m.is_remote_frame, where + ": remote")
        check(g["fd"] == m.is_fd, where + ": fd")
        check(g["brs"] == m.bitrate_switch, where + ": brs")
        check(g["esi"] == m.error_state_indicator, where + ": esi")
        if m.is_remote_frame:
            check(g["len"] == 0, where + ": python-can writes remote requests without a length")
        else:
            check(g["len"] == len(m.data), where + ": length")
            check(g["data"] == bytes(m.data).hex().upper(), where + ": data")
    return len(msgs)


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    tool, workdir = sys.argv[1], sys.argv[2]
    print("python-can", can.__version__)
    n1 = tcss_to_python(tool, workdir)
    n2 = python_to_tcss(tool, workdir)
    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    print("interop ok: python-can read %d frames tcss wrote; tcss read %d frames python-can wrote" % (n1, n2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
