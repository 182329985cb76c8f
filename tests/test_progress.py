"""Progress on long work: the reporter, the CLI's progress line on a terminal, --quiet and --verbose.

The line must show on a terminal (a pseudo-terminal here) and nowhere else:
never with ``--json``, ``--quiet``, or when stderr is not a terminal; and it
must leave stdout as it was.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from milp_topo.cli.progress_display import ProgressLine, format_state, showing_progress, verbose_options
from milp_topo.core.contract import progress
from milp_topo.core.contract.progress import ProgressState
from milp_topo.core.contract.solution import relative_gap

pytestmark = pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")

# --- the reporter -------------------------------------------------------------------------


def test_update_is_a_no_op_without_a_display(capsys):
    assert not progress.active()
    progress.update("highs", best=3.0, bound=2.0, note="root 1/2")
    progress.reset(note="x")
    assert progress.snapshot() is None
    assert capsys.readouterr() == ("", "")


def test_the_state_carries_what_was_reported_and_keeps_what_was_not():
    seen: list[ProgressState] = []
    with progress.reporting(seen.append, interval=None):
        assert progress.active()
        progress.update("presolve", best=12.0)
        progress.update("highs", bound=9.0, note="root 3/30")
        progress.update(best=11.0)
        progress.update(best=11.5)  # another root's tree, dearer: the least is kept
        state = progress.snapshot()
        assert (state.stage, state.best, state.bound, state.note) == ("highs", 11.0, 9.0, "root 3/30")
        progress.update(note="")  # clears the note
        assert progress.snapshot().note is None
        progress.reset(note="point 2")
        state = progress.snapshot()
        assert (state.stage, state.best, state.bound, state.note) == ("highs", None, None, "point 2")
    assert not progress.active() and progress.snapshot() is None
    assert [s.note for s in seen] == ["point 2"]  # interval None: drawn once, at the end


def test_elapsed_counts_from_the_start_of_reporting():
    with progress.reporting(lambda state: None, interval=None):
        first = progress.snapshot().elapsed
        time.sleep(0.05)
        second = progress.snapshot().elapsed
    assert 0 <= first < second and second >= 0.05


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e6])
def test_the_gap_is_relative_and_unit_free(scale):
    state = ProgressState("highs", best=12.0 * scale, bound=9.0 * scale)
    assert state.gap == pytest.approx(0.25)
    assert state.gap == relative_gap(state.best, state.bound)  # the same rule as a Solution's gap


def test_the_gap_needs_both_values_and_follows_the_solutions_rule_at_zero():
    assert ProgressState(best=3.0).gap is None and ProgressState(bound=3.0).gap is None
    assert ProgressState(best=0.0, bound=0.0).gap == 0.0
    assert ProgressState(best=5.0, bound=6.0).gap == 0.0  # never negative
    assert ProgressState(best=0.0, bound=-1.0).gap == float("inf")


def test_update_never_raises_on_bad_values():
    with progress.reporting(lambda state: None, interval=None):
        progress.update(object(), best="not a number", bound=float("nan"), note=12)
        state = progress.snapshot()
    assert state.best is None and state.bound is None and state.note == "12"


def test_the_display_is_refreshed_by_a_thread_and_closed_at_the_end():
    class Recorder:
        def __init__(self):
            self.states, self.closed, self.threads = [], False, set()

        def show(self, state):
            self.states.append(state)
            self.threads.add(threading.current_thread().name)

        def close(self):
            self.closed = True

    rec = Recorder()
    with progress.reporting(rec, interval=0.01):
        progress.update("highs", best=2.0, bound=1.0)
        deadline = time.monotonic() + 5
        while len(rec.states) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
    assert len(rec.states) >= 3 and rec.closed
    assert "milp-topo-progress" in rec.threads
    assert rec.states[-1].stage == "highs" and rec.states[-1].gap == pytest.approx(0.5)
    assert not any(t.name == "milp-topo-progress" for t in threading.enumerate())


def test_a_failing_display_never_stops_the_work():
    calls = []

    def broken(state):
        calls.append(state)
        raise RuntimeError("terminal gone")

    with progress.reporting(broken, interval=0.01):
        progress.update("highs")
        time.sleep(0.1)
        progress.update("final check")
    assert len(calls) == 1  # called once, then no more


def test_reporting_nests_and_puts_the_outer_display_back():
    outer, inner = [], []
    with progress.reporting(outer.append, interval=None):
        progress.update("outer", best=5.0)
        with progress.reporting(inner.append, interval=None):
            progress.update("inner")
        assert progress.snapshot().stage == "outer" and progress.snapshot().best == 5.0
    assert [s.stage for s in inner] == ["inner"] and [s.stage for s in outer] == ["outer"]


def test_concurrent_updates_are_safe():
    """Updates and reads hold the reporter's lock, so no state is ever half written; the best is the least.

    Races are rare in a run (the threads would have to switch inside an update),
    so the lock is checked directly: while the test holds it, an update from
    another thread must wait and write nothing, and a read must wait too.  Then
    four threads update at once (switching every microsecond): every state drawn
    or read names one update's (thread, step) in its stage, bound and note, and the
    best is the least cost any thread reported.
    """
    with progress.reporting(lambda state: None, interval=None):
        reporter = progress._active
        wrote, got = threading.Event(), threading.Event()
        with reporter.lock:
            writer = threading.Thread(target=lambda: (progress.update("w", best=1.0, bound=0.5, note="n"), wrote.set()))
            getter = threading.Thread(target=lambda: (progress.snapshot(), got.set()))
            writer.start()
            getter.start()
            assert not wrote.wait(0.2) and not got.wait(0.05)  # both wait for the lock
            assert (reporter.stage, reporter.best, reporter.bound, reporter.note) == (None, None, None, None)
        writer.join(5)
        getter.join(5)
        assert wrote.is_set() and got.is_set()
        assert progress.snapshot().stage == "w"

    steps = 3000
    seen: list[ProgressState] = []
    costs = {k: [float((7919 * (k * steps + i)) % 100_003) + 1.0 for i in range(steps)] for k in range(4)}

    def worker(k):
        for i in range(steps):
            progress.update(f"stage {k}", best=costs[k][i], bound=float(k * steps + i), note=f"{k}:{i}")

    def read() -> None:
        while any(t.is_alive() for t in threads):
            seen.append(progress.snapshot())

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        # On a loaded machine the reader may be scheduled rarely while the workers run: the run is
        # repeated (up to 5 times, the states pooled) until more than 100 states were drawn or read.
        for _ in range(5):
            with progress.reporting(seen.append, interval=0.0005):
                threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
                reader = threading.Thread(target=read)
                for t in threads:
                    t.start()
                reader.start()
                for t in threads:
                    t.join()
                reader.join()
                final = progress.snapshot()
            if len([s for s in seen if s is not None and s.stage is not None]) > 100:
                break
    finally:
        sys.setswitchinterval(old)
    states = [s for s in seen if s is not None and s.stage is not None]
    assert len(states) > 100, len(states)
    for state in states:
        k, i = (int(x) for x in state.note.split(":"))
        assert (state.stage, state.bound) == (f"stage {k}", float(k * steps + i)), state
    assert final.best == min(min(c) for c in costs.values())


# --- the line's text and the flags ---------------------------------------------------------


def test_the_line_shows_stage_best_bound_gap_time_and_note():
    text = format_state(ProgressState("highs", 12.0, 9.0, "root 3/30", 4.25), label="solve")
    assert text == "solve 4.2 s | root 3/30 | highs | best 12 | bound 9 | gap 25.00%"
    assert format_state(ProgressState("gomory-hu", elapsed=3723.0)) == "62 min 03 s | gomory-hu"
    assert "gap inf" in format_state(ProgressState("x", best=0.0, bound=-1.0))


class _FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def _args(**given):
    return argparse.Namespace(**{"json": False, "quiet": False, "verbose": False, **given})


def test_the_line_is_drawn_on_a_terminal_trimmed_and_cleared():
    term = _FakeTerminal()
    with showing_progress(_args(), label="solve", stream=term):
        progress.update("highs", best=12.0, bound=9.0)
        time.sleep(0.4)  # at least one draw of the refresh thread
        progress.update(note="n" * 200)
    text = term.getvalue()
    assert " s | highs | best 12 | bound 9 | gap 25.00%" in text and text.count("solve ") >= 2
    drawn = [part for part in text.split("\r") if part.strip()]
    assert drawn and all(len(part) <= 79 for part in drawn)  # 80 columns when the width is unknown
    assert text.endswith("\r") and text.rstrip("\r").split("\r")[-1].strip() == ""  # cleared at the end


@pytest.mark.parametrize(
    "given, stream",
    [({}, io.StringIO()), ({"json": True}, _FakeTerminal()), ({"quiet": True}, _FakeTerminal())],
    ids=["not-a-terminal", "json", "quiet"],
)
def test_no_line_off_a_terminal_or_with_json_or_quiet(given, stream):
    with showing_progress(_args(**given), label="solve", stream=stream):
        assert not progress.active()
        progress.update("highs", best=1.0)
    assert stream.getvalue() == ""


def test_a_tee_log_replaces_the_line():
    term = _FakeTerminal()
    with showing_progress(_args(), label="solve", log=True, stream=term):
        assert not progress.active()
    assert term.getvalue() == ""


def test_verbose_sets_tee_only_for_methods_that_declare_it():
    assert verbose_options(_args(verbose=True), "milp", {"threads": 1}) == {"tee": True, "threads": 1}
    assert verbose_options(_args(verbose=True), "greedy", {}) == {}
    assert verbose_options(_args(verbose=True), "milp", {"tee": False}) == {"tee": False}  # explicit wins
    assert verbose_options(_args(), "milp", {}) == {}
    assert verbose_options(_args(verbose=True), "no-such-method", {}) == {}


def test_a_progress_line_without_a_terminal_size_uses_80_columns():
    line = ProgressLine(_FakeTerminal())
    try:
        assert line.width() == 80
    finally:
        line.close()


# --- the command line on a pseudo-terminal -------------------------------------------------

needs_pty = pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal (POSIX)")


def _run(args, *, tty: bool, columns: int = 200, timeout: float = 300) -> tuple[int, str, str]:
    """Run ``python -m milp_topo ARGS`` with stderr on a pseudo-terminal (``tty``) or a pipe."""
    argv = [sys.executable, "-m", "milp_topo", *map(str, args)]
    if not tty:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
        return done.returncode, done.stdout, done.stderr
    import fcntl
    import struct
    import termios

    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    try:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)
    finally:
        os.close(slave)
    chunks: list[bytes] = []

    def read():  # drain the terminal while the command runs, so that it never blocks on a full buffer
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the command closed the terminal
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
        reader.join(timeout=10)
        os.close(master)
    return proc.returncode, out.decode(), b"".join(chunks).decode(errors="replace")


@pytest.fixture(scope="module")
def medium_instance(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("progress") / "mixed100.json"
    code, _, err = _run(
        # a model is built and solved (a few seconds): the line is redrawn several times
        ["generate", "--traffic", "mixed", "--nodes", 100, "--hmax", 10, "--seed", 0, "-o", path],
        tty=False,
    )
    assert code == 0, err
    return path


def _without_times(doc):
    if isinstance(doc, dict):
        return {k: _without_times(v) for k, v in doc.items() if "seconds" not in k}
    if isinstance(doc, list):
        return [_without_times(v) for v in doc]
    return doc


@needs_pty
def test_the_progress_line_shows_on_a_terminal(medium_instance, tmp_path):
    out_file = tmp_path / "sol.json"
    code, out, err = _run(["solve", medium_instance, "--time-limit", 4, "-o", out_file], tty=True, columns=100)
    assert code == 0, err
    draws = [part for part in err.split("\r") if part.strip()]
    assert len(draws) >= 3, err  # the line is redrawn in place: carriage returns, several draws
    assert all(part.startswith("solve ") for part in draws), err
    assert any("| final check: " in part and "| best" in part for part in draws), err
    assert all(len(part) <= 99 for part in draws), err  # never wraps on a 100-column terminal
    assert "\n" not in err and err.rstrip("\r").split("\r")[-1].strip() == ""  # one line, cleared at the end
    assert "\r" not in out and "| final check" not in out and out.startswith("instance ")
    assert json.loads(out_file.read_text())["method"] == "milp"


@needs_pty
@pytest.mark.parametrize("flag", ["--json", "--quiet"])
def test_no_progress_line_with_json_or_quiet(paper_example_path, flag):
    code, out, err = _run(["solve", paper_example_path, flag], tty=True)
    assert code == 0 and err == ""
    if flag == "--json":
        assert json.loads(out)["status"] == "optimal"


def test_no_progress_line_when_stderr_is_not_a_terminal(paper_example_path):
    code, out, err = _run(["solve", paper_example_path], tty=False)
    assert code == 0 and err == "" and "status    optimal" in out


@needs_pty
def test_the_display_leaves_stdout_unchanged(paper_example_path, tmp_path):
    shown = tmp_path / "shown.json"
    code, text_on_tty, err = _run(["solve", paper_example_path, "-o", shown], tty=True)
    assert code == 0 and "| final check" in err  # the line was drawn
    code, text_off, err_off = _run(["solve", paper_example_path], tty=False)
    assert code == 0 and err_off == ""

    def strip(text):
        return [line for line in text.splitlines() if not line.startswith("time ")]

    assert strip(text_on_tty) == strip(text_off)
    code, blob, _ = _run(["solve", paper_example_path, "--json"], tty=True)
    assert _without_times(json.loads(shown.read_text())) == _without_times(json.loads(blob))


@needs_pty
@pytest.mark.parametrize(
    "args, expected",
    [
        (["certify", "--workers", "1"], " s | bnb 2/2 | "),  # one after the other: the second runs last
        (["pareto", "--method", "greedy"], " s | greedy point "),
    ],
    ids=["certify", "pareto"],
)
def test_certify_and_pareto_show_the_line(paper_example_path, args, expected):
    code, out, err = _run([args[0], paper_example_path, *args[1:]], tty=True)
    assert code == 0 and expected in err, err
    assert all(part.startswith(f"{args[0]} ") for part in err.split("\r") if part.strip()), err
    assert "\r" not in out
    code, _, err = _run([args[0], paper_example_path, *args[1:], "--quiet"], tty=True)
    assert code == 0 and err == ""


@needs_pty
def test_verbose_shows_highs_log_on_stderr_and_keeps_json_on_stdout(paper_example_path):
    # --no-shortcut: HiGHS runs even when the Gomory-Hu tree is feasible
    code, out, err = _run(["solve", paper_example_path, "--verbose", "--no-shortcut", "--json"], tty=True)
    assert code == 0
    assert json.loads(out)["status"] == "optimal"  # no log line in the JSON
    assert "HiGHS" in err and "final check" not in err  # the log, instead of the progress line


def test_the_display_is_closed_when_the_work_fails():
    closed = []

    class Display:
        def show(self, state):
            pass

        def close(self):
            closed.append(True)

    with pytest.raises(ValueError, match="bad root"), progress.reporting(Display(), interval=0.01):
        raise ValueError("bad root")
    assert closed == [True] and not progress.active()


@needs_pty
def test_an_error_during_the_work_is_one_line_after_the_cleared_progress_line(paper_example_path):
    code, out, err = _run(["solve", paper_example_path, "--root", "ZZZ"], tty=True)
    assert code == 2 and out == ""
    shown = err.replace("\r\n", "\n").rstrip("\n").split("\r")[-1]  # what the terminal keeps last
    assert shown.startswith("milp-topo: error: ") and "ZZZ" in shown and "\n" not in shown
    assert err.rstrip("\r\n").split("\r")[-2].strip() == ""  # the line was cleared before the error
