"""``quadlab maps``: list, check and plot, with one-line errors and exit 2 on bad input."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from quadlab.experiments.cli import main
from quadlab.maps import bundled_names


def test_list_prints_bundled_names(capsys):
    assert main(["maps", "list"]) == 0
    assert capsys.readouterr().out.split() == bundled_names()


def test_check_good_maps(capsys, shared_map):
    assert main(["maps", "check", "lab_maze_1", str(shared_map("maze_2022_1.json"))]) == 0
    assert "ok" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{nope", "not valid JSON"),
        ('{"bounds": {"extents": [0, 1, 0, 1, 0, 1]}, "start": [5, 5, 5]}', "start"),
        (
            '{"bounds": {"extents": [0, 4, 0, 4, 0, 4]}, "blocks": [{"extents": [0,2,0,2,0,2]}],'
            ' "start": [1, 1, 1]}',
            "inside an obstacle",
        ),
    ],
)
def test_check_bad_file_is_one_line_and_exit_2(tmp_path, capsys, text, words):
    f = tmp_path / "broken.json"
    f.write_text(text)
    assert main(["maps", "check", "lab_maze_1", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(f) in err and words in err


def test_unknown_map_and_bad_usage_exit_2(capsys):
    assert main(["maps", "check", "no_such_map"]) == 2
    assert main(["maps", "frobnicate"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "no_such_map" in err[0] and "frobnicate" in err[1]


def test_plot_writes_png(tmp_path):
    out = tmp_path / "maze.png"
    assert main(["maps", "plot", "lab_maze_1", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_console_script_installed():
    exe = shutil.which("quadlab")
    if exe is None:
        pytest.skip("quadlab console script not on PATH")
    r = subprocess.run([exe, "maps", "check", "nope"], capture_output=True, text=True, check=False)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_a_command_imports_only_what_it_runs():
    """``quadlab maps list`` registers and imports its own command only: no compiled
    kernels (numba), no solvers (scipy, casadi), no simulator (a structural check; its wall
    time is in experiments/benchmarks/bench_cli_start.py)."""
    import subprocess
    import sys

    code = (
        "import sys; from quadlab.experiments.cli.main import main; main(['maps', 'list']); "
        "print(sorted(m for m in ('numba', 'scipy', 'casadi', 'quadlab.control', "
        "'quadlab.planners.grid') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout


def test_a_cut_pipe_ends_the_command_quietly():
    """``quadlab ... | head``: a reader that goes away before the output is written ends the
    command with 141 (128 + SIGPIPE, what a shell reports) and no traceback."""
    import subprocess
    import sys

    p = subprocess.Popen(
        [sys.executable, "-m", "quadlab.experiments.cli", "maps", "list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    p.stdout.close()  # before the interpreter has started: every write meets a closed pipe
    err = p.stderr.read().decode()
    p.stderr.close()
    assert p.wait(timeout=60) == 141, err
    assert err == ""


def test_a_cut_pipe_on_a_stream_without_a_descriptor_ends_the_same(monkeypatch, capsys):
    """Called from Python with stdout a stream of the caller's (no file descriptor), a
    ``BrokenPipeError`` from the command still ends it with 141, the stream left as it was."""
    import quadlab.experiments.cli.maps as maps_cli

    def cut(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(maps_cli, "_list", cut, raising=True)
    assert main(["maps", "list"]) == 141
    assert capsys.readouterr().err == ""
