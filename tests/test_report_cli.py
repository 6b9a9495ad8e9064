"""`spmkin reproduce` at the command line without running the studies: progress lines when the
output is not a terminal, the interrupt message, and --help's promise for --quick."""

import argparse

from spmkin.cli.studies import add_commands, cmd_reproduce


def _args(tmp_path, *extra):
    parser = argparse.ArgumentParser(prog="spmkin")
    add_commands(parser.add_subparsers(), "preset or TOML file")
    return parser, parser.parse_args(["reproduce", "--quick", "--out", str(tmp_path / "r"),
                                      *extra])


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path, capsys):
    _, args = _args(tmp_path)

    def run(design, out, options, progress=None, **kwargs):
        progress("mechanism pictures")
        progress("accuracy study: pilot (n = 300, seed 0)")
        return {"claims": [], "spmkin_claims": [], "seconds": 0.1}

    assert cmd_reproduce(args, run=run) == 0
    err = capsys.readouterr().err.splitlines()
    lines = [ln for ln in err if ln.startswith("[")]
    assert len(lines) == 2 and "mechanism pictures" in lines[0] and " s " in lines[0]
    assert lines[1].startswith("[2]")


def test_interrupt_names_the_untouched_folder(tmp_path, capsys):
    _, args = _args(tmp_path)

    def run(*a, **k):
        raise KeyboardInterrupt

    assert cmd_reproduce(args, run=run) == 130
    err = capsys.readouterr().err
    assert "is left as it was" in err and ".interrupted/report.md" in err


def test_quick_help_promises_no_seconds_it_cannot_keep(tmp_path):
    parser, _ = _args(tmp_path)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    text = sub.choices["reproduce"].format_help()
    assert "< 30 s" not in text and "warm" in text
