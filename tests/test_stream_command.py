"""``spmkin stream`` options: a bad one is a one-line message naming it, exit code 2, no
traceback; every option's help states its unit and default."""

import argparse
import os
import socket
import subprocess
import sys

from spmkin.cli import build_parser, main

CMD = [sys.executable, "-m", "spmkin.cli", "stream"]


def test_bad_options_are_one_line_naming_the_option_exit_2(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text("t,theta1A,theta1B,theta1C,theta3A\n")
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    port = busy.getsockname()[1]
    cases = {
        "--udp": ["--udp", f"127.0.0.1:{port}"],  # in use
        "--rate": ["--replay", str(log), "--rate", "0"],
        "--rate ": ["--replay", str(log), "--rate", "-5"],
        "--near-singular": ["--near-singular", "-3"],
        "--sensors": ["--sensors", "theta1A,theta1B,theta1C,theta9Z"],
        "--sensors ": ["--sensors", "theta1A,theta1A,theta1B"],
        "--replay": ["--replay", str(tmp_path / "missing.csv")],
        "-o/--output": ["-o", str(tmp_path / "no" / "such" / "out.csv")],
        "input": [str(tmp_path / "missing.csv")],
        "--sigma-deg": ["--sigma-deg", "abc"],
        "--sigma-deg ": ["--sigma-deg", "0"],
        "--idle-timeout": ["--udp", "127.0.0.1:0", "--idle-timeout", "nan"],
        "--initial": ["--sensors", "theta1A,theta1B,theta1C"],
        "--udp-out": ["--udp-out", "localhost"],
        "--udp-out ": ["--udp-out", "127.0.0.1:0"],  # no destination port
        "--udp-out  ": ["--udp-out", "nohost.invalid:9"],  # .invalid never resolves
        "--design": ["--design", str(tmp_path / "nope.toml")],
    }
    if os.path.exists("/dev/full"):  # a full disk: one line, exit 2, not a traceback
        cases["failed: No space left"] = [str(log), "-o", "/dev/full"]
    try:
        # three as real processes (exit code, no traceback), all of them in-process
        real = ("--udp", "-o/--output", "--sigma-deg")
        procs = {name: subprocess.Popen(CMD + cases[name], stdin=subprocess.DEVNULL,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True) for name in real}
        results = {name: (p.communicate(timeout=60), p.returncode)
                   for name, p in procs.items()}
        for name, args in cases.items():
            try:
                code = main(["stream", *args])
            except SystemExit as exc:  # argparse's own checks
                code = exc.code
            out, err = capsys.readouterr()
            results[name + " (in-process)"] = ((out, err), code)
    finally:
        busy.close()
    for name, ((out, err), code) in results.items():
        option = name.replace(" (in-process)", "").strip()
        assert code == 2, (name, code, err)
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, (name, err)
        assert option in err, (name, err)
        assert out == "", (name, out)
    assert "theta9Z" in results["--sensors (in-process)"][0][1]
    assert "in use" in results["--udp"][0][1]
    assert not (tmp_path / "no").exists()


def test_every_option_states_its_unit_and_default():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    stream = sub.choices["stream"]
    units = {"--sigma-deg": "deg", "--rate": "samples/s", "--idle-timeout": "(s",
             "--near-singular": "sigmas", "--initial": "deg"}
    for action in stream._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        name = action.option_strings[-1] if action.option_strings else action.dest
        text = action.help or ""
        assert "default" in text, (name, text)
        assert units.get(name, "") in text, (name, text)
