"""Interruptions: resume with nothing but the run directory, exact resume, one writer per directory,
Ctrl-C/SIGTERM in real subprocesses (exit 130, what finished is kept), kill -9 at random moments."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from algorithms.runner import load_run_config, resolve_config, train
from cli.main import cli
from navsim.files import DirectoryLock, DirectoryLockedError, atomic_path

#: metrics columns that measure time, not learning: the only ones allowed to differ between two runs
TIMING_COLUMNS = {"wall_s", "env_steps_per_s", "learner_updates_per_s", "experiences_per_s", "regression_s"}
TINY_SETTINGS = {
    "q-learning": {},
    "ppo": {},
    "apex-dqn": {"mode": "sync", "learning_starts": "1000", "n_actors": "2"},
    "fqi": {"round_steps": "2000", "n_regression_iterations": "3", "n_estimators": "5", "n_jobs": "1"},
    "autopilot": {"population": "2", "search_max_steps": "200"},
}
ENV = {**os.environ, "CI": "true", "PYTHONUNBUFFERED": "1"}


def _metrics(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(fh)]


def _navsim(*args: str, cwd: Path | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cli.main", *args], cwd=cwd, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(predicate, timeout_s: float, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"process ended early ({proc.returncode}): {proc.communicate()[1][-2000:]}")
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.1)


def _rows(path: Path) -> int:
    if not path.is_file():
        return 0
    return max(0, len(path.read_text().splitlines()) - 1)


# ------------------------------------------------------------------ resume
@pytest.mark.parametrize("algo", sorted(TINY_SETTINGS))
def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(tmp_path, algo):
    settings = {"n_vessels": "8", "eval_every_iterations": "2", "checkpoint_every_iterations": "3",
                **TINY_SETTINGS[algo]}
    resolved = resolve_config(algo, settings=settings, overrides={"steps": 9000, "seed": 3})
    train(resolved, tmp_path / "through", quiet=True)
    train(resolved, tmp_path / "cut", quiet=True, stop_after_iterations=4)
    assert _rows(tmp_path / "cut" / "metrics.csv") == 4
    train(load_run_config(tmp_path / "cut"), tmp_path / "cut", resume=True, quiet=True)
    through, cut = _metrics(tmp_path / "through" / "metrics.csv"), _metrics(tmp_path / "cut" / "metrics.csv")
    assert len(through) == len(cut) >= 9
    assert cut == through


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("interrupts") / "ql"
    resolved = resolve_config("q-learning", settings={"n_vessels": "8", "eval_every_iterations": "1000"},
                              overrides={"steps": 2000, "seed": 0})
    train(resolved, out, quiet=True)
    return out


def test_resume_needs_only_the_run_directory(small_run, tmp_path):
    result = CliRunner().invoke(cli, ["train", "--resume", str(small_run), "--steps", "4000"])
    assert result.exit_code == 0, result.output
    assert "finished" in result.output and "4,0" in result.output
    rows = _metrics(small_run / "metrics.csv")
    assert [int(r["iteration"]) for r in rows] == list(range(1, len(rows) + 1))  # the metrics continue
    assert int(rows[-1]["env_steps"]) >= 4000


def test_resume_with_a_different_algo_is_a_named_error(small_run):
    before = (small_run / "metrics.csv").read_bytes()
    result = CliRunner().invoke(cli, ["train", "--resume", str(small_run), "--algo", "ppo"])
    assert result.exit_code == 2
    assert "does not match the run" in result.output and "q-learning" in result.output
    assert (small_run / "metrics.csv").read_bytes() == before
    same = CliRunner().invoke(cli, ["train", "--resume", str(small_run), "--algo", "q-learning"])
    assert same.exit_code == 0, same.output


def test_a_new_run_without_algo_is_a_named_error(tmp_path):
    result = CliRunner().invoke(cli, ["train", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2 and "--algo is required" in result.output


# ------------------------------------------------------------------ one writer
def test_a_live_holder_blocks_a_second_writer(small_run):
    before = (small_run / "metrics.csv").read_bytes()
    with DirectoryLock(small_run, what="run directory"):
        result = CliRunner().invoke(cli, ["train", "--resume", str(small_run), "--steps", "8000"])
        forced = CliRunner().invoke(cli, ["train", "--algo", "q-learning", "--out", str(small_run), "--force"])
    for r in (result, forced):
        assert r.exit_code == 2, r.output
        assert f"in use by process {os.getpid()}" in r.output
    assert (small_run / "metrics.csv").read_bytes() == before


def test_a_lock_left_by_a_killed_process_does_not_block(tmp_path):
    code = ("import sys, time; from navsim.files import DirectoryLock; "
            "lock = DirectoryLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(DirectoryLockedError, match=f"process {holder.pid}"):
        DirectoryLock(tmp_path).acquire()
    holder.kill()
    holder.wait()
    with DirectoryLock(tmp_path):  # the OS released the dead holder's lock
        pass


def test_atomic_path_leaves_the_old_file_on_failure(tmp_path):
    target = tmp_path / "data.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["data.csv"]


def test_taking_the_lock_removes_temporaries_a_killed_writer_left(tmp_path):
    from navsim.campaign.storage import CAMPAIGN_LAYOUT
    from navsim.output_dirs import write_marker

    (tmp_path / "chunks").mkdir()
    leftovers = [tmp_path / "campaign_success.tmp-22113.png", tmp_path / "chunks" / "chunk-0003.tmp-7.json"]
    own = tmp_path / f"tracks.tmp-{os.getpid()}.npz"
    # a temporary of a name the campaign does not write is not navsim's (docs/output_safety.md)
    keep = [tmp_path / "runs.csv", tmp_path / "notes.tmp-draft.txt", own, tmp_path / "chunks" / "mine.tmp-7.csv"]
    for path in leftovers + keep:
        path.write_text("x")
    with DirectoryLock(tmp_path):  # a lock without a layout removes nothing
        pass
    assert all(p.exists() for p in leftovers + keep)
    write_marker(tmp_path, CAMPAIGN_LAYOUT)
    with DirectoryLock(tmp_path, layout=CAMPAIGN_LAYOUT):
        pass
    assert not any(p.exists() for p in leftovers) and all(p.exists() for p in keep)


# ------------------------------------------------------------------ signals in real subprocesses
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_train_stops_on_a_signal_keeps_a_checkpoint_and_says_how_to_resume(tmp_path, sig):
    out = tmp_path / "run"
    proc = _navsim("train", "--algo", "q-learning", "--steps", "100000000", "--seed", "1", "--out", str(out),
                   "--set", "n_vessels=8", "--set", "eval_every_iterations=1000", "--set",
                   "checkpoint_every_iterations=1000")
    _wait_for(lambda: _rows(out / "metrics.csv") >= 2, 120, proc)
    time.sleep(random.Random(int(sig)).uniform(0.0, 0.5))  # a seeded random moment of the iterations
    sent = time.monotonic()
    os.kill(proc.pid, sig)
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10
    assert proc.returncode == 130, stderr
    assert f"navsim train --resume {out}" in stderr and "Traceback" not in stderr
    assert (out / "checkpoints" / "latest.pt").is_file()
    settings = {"n_vessels": "8", "eval_every_iterations": "1000", "checkpoint_every_iterations": "1000"}
    # SIGTERM as SIGINT: the resumed run equals an uninterrupted one (it used to differ from the signal's iteration)
    _equals_an_uninterrupted_run(out, "q-learning", settings, tmp_path, seed=1)


def _final_eval(run_dir: Path) -> dict:
    import json

    return {k: v for k, v in json.loads((run_dir / "final_eval.json").read_text()).items() if "wall" not in k}


def _sets(settings: dict[str, str]) -> list[str]:
    return [word for key, value in settings.items() for word in ("--set", f"{key}={value}")]


def _equals_an_uninterrupted_run(cut: Path, algo: str, settings: dict[str, str], tmp_path: Path,
                                 seed: int = 3) -> None:
    """Finish the interrupted run ``cut`` two iterations past its last row (``train --resume --steps``) and
    compare metrics.csv and final_eval.json with an uninterrupted run of that budget."""
    rows = _metrics(cut / "metrics.csv")
    per_iteration = int(rows[0]["env_steps"]) if rows else 1000
    budget = (int(rows[-1]["env_steps"]) if rows else 0) + 2 * per_iteration
    resumed = CliRunner().invoke(cli, ["train", "--resume", str(cut), "--steps", str(budget)])
    assert resumed.exit_code == 0, resumed.output
    reference = resolve_config(algo, settings=settings, overrides={"steps": budget, "seed": seed})
    train(reference, tmp_path / "through", quiet=True)
    through = _metrics(tmp_path / "through" / "metrics.csv")
    assert len(through) >= len(rows) + 2
    assert _metrics(cut / "metrics.csv") == through
    assert _final_eval(cut) == _final_eval(tmp_path / "through")


def _signal_after_rows(out: Path, delay_s: float, signals: tuple[int, ...], gap_s: float = 0.0) -> threading.Thread:
    """A thread that sends ``signals`` to this process ``delay_s`` after ``out``'s first metrics row (a run of
    an endless budget: the signal always lands in the middle of it)."""

    def send() -> None:
        deadline = time.monotonic() + 300
        while _rows(out / "metrics.csv") < 1 and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(delay_s)
        for sig in signals:
            os.kill(os.getpid(), sig)
            time.sleep(gap_s)

    thread = threading.Thread(target=send, daemon=True)
    thread.start()
    return thread


@contextlib.contextmanager
def _stray_signals_recorded():
    """A signal that reaches this process outside the command (the run ended early) is recorded, never fatal."""
    stray: list[int] = []
    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {sig: signal.signal(sig, lambda signum, frame: stray.append(signum)) for sig in sigs}
    try:
        yield stray
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: runs of the signal tests: frequent evaluations and checkpoints on the short straight channel in calm water, no
#: background evaluation (its process costs seconds to start); the interrupted run has an endless budget (only the
#: signal ends it)
SIGNAL_SETTINGS = {"n_vessels": "8", "eval_every_iterations": "2", "checkpoint_every_iterations": "3",
                   "eval_process": "off", "channel": "straight", "scenarios": "calm", "eval_scenario": "calm"}


@pytest.mark.parametrize("algo, sig", [("q-learning", signal.SIGTERM), ("ppo", signal.SIGINT),
                                       ("apex-dqn", signal.SIGTERM), ("fqi", signal.SIGHUP),
                                       ("autopilot", signal.SIGTERM)])
def test_a_signal_at_a_seeded_random_moment_resumes_exactly(tmp_path, algo, sig):
    """A real signal (sent to this process by a thread: the handlers are the ones `navsim train` installs) at a
    seeded random moment of the iterations; the resumed run equals an uninterrupted one."""
    settings = {**SIGNAL_SETTINGS, **TINY_SETTINGS[algo]}
    cut = tmp_path / "cut"
    delay = random.Random(f"issue-27-{algo}").uniform(0.0, 0.5)
    with _stray_signals_recorded() as stray:
        sender = _signal_after_rows(cut, delay, (sig,))
        result = CliRunner().invoke(cli, ["train", "--algo", algo, "--steps", "100000000", "--seed", "3", "--out",
                                          str(cut), *_sets(settings)])
        sender.join(timeout=310)
    assert not stray and result.exit_code == 130, result.output
    assert f"checkpoint saved in {cut}; resume with: navsim train --resume {cut}" in result.output
    _equals_an_uninterrupted_run(cut, algo, settings, tmp_path)


def test_a_second_signal_stops_in_the_iteration_and_keeps_the_last_consistent_checkpoint(tmp_path, monkeypatch):
    """Two signals inside one iteration, after the learner has stepped: the state then is one no uninterrupted
    run passes through, so it is not saved; the resume starts from the last periodic checkpoint."""
    from algorithms.qlearning import TabularQLearning

    original = TabularQLearning.run_iteration
    calls = []

    def interrupted_iteration(self):
        result = original(self)  # the learner has moved on: counters, table, environment, RNG
        calls.append(1)
        if len(calls) == 5:
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)
        return result

    monkeypatch.setattr(TabularQLearning, "run_iteration", interrupted_iteration)
    settings = {**SIGNAL_SETTINGS, "eval_every_iterations": "1"}
    cut = tmp_path / "cut"
    result = CliRunner().invoke(cli, ["train", "--algo", "q-learning", "--steps", "100000000", "--seed", "3",
                                      "--out", str(cut), *_sets(settings)])
    assert result.exit_code == 130, result.output
    assert "the last checkpoint in" in result.output and "is at iteration 3" in result.output
    assert f"resume with: navsim train --resume {cut}" in result.output and "Traceback" not in result.output
    monkeypatch.setattr(TabularQLearning, "run_iteration", original)
    assert _rows(cut / "metrics.csv") == 4  # the 5th iteration's row was never written
    _equals_an_uninterrupted_run(cut, "q-learning", settings, tmp_path)


@pytest.mark.parametrize("stage", ["setup", "final evaluation"])
def test_a_signal_in_start_up_or_the_final_evaluation_exits_130_with_the_resume_line(tmp_path, monkeypatch, stage):
    from algorithms.qlearning import TabularQLearning
    from algorithms.trainer import Trainer

    target, name = (TabularQLearning, "setup") if stage == "setup" else (Trainer, "finish")
    original = getattr(target, name)

    def signalled(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # its handler raises right here, in the main thread
        return original(self, *args, **kwargs)

    monkeypatch.setattr(target, name, signalled)
    settings = {**SIGNAL_SETTINGS, "eval_every_iterations": "2"}
    cut = tmp_path / "cut"
    result = CliRunner().invoke(cli, ["train", "--algo", "q-learning", "--steps", "4096", "--seed", "3",
                                      "--out", str(cut), *_sets(settings)])
    assert result.exit_code == 130, result.output
    assert "Aborted" not in result.output and "Traceback" not in result.output
    assert f"resume with: navsim train --resume {cut}" in result.output
    if stage == "setup":
        assert "before the first checkpoint" in result.output and _rows(cut / "metrics.csv") == 0
    else:
        assert "checkpoint saved in" in result.output and not (cut / "final_eval.json").exists()
    monkeypatch.setattr(target, name, original)
    resumed = CliRunner().invoke(cli, ["train", "--resume", str(cut)])
    assert resumed.exit_code == 0, resumed.output
    reference = resolve_config("q-learning", settings=settings, overrides={"steps": 4096, "seed": 3})
    train(reference, tmp_path / "through", quiet=True)
    assert _metrics(cut / "metrics.csv") == _metrics(tmp_path / "through" / "metrics.csv")
    assert _final_eval(cut) == _final_eval(tmp_path / "through")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_every_command_turns_a_signal_into_one_line_and_exit_130(sig):
    import click

    from cli.errors import reports_errors

    @click.command()
    @reports_errors
    def slow() -> None:
        os.kill(os.getpid(), sig)
        time.sleep(1.0)  # not reached: the handler raises at once

    with _stray_signals_recorded() as stray:  # without the command's own handlers the signal would end pytest
        result = CliRunner().invoke(slow, [])
    assert not stray and result.exit_code == 130
    assert result.output.strip() == f"interrupted (signal {signal.Signals(sig).name}): the command did not finish"


TINY_GRID = """
[campaign]
name = "kill"
vessels_per_case = 2
chunk_conditions = 1

[[grid]]
tide = ["ebb"]
current_speed_kn = [0.4, 0.8]
wind_speed_kn = [20.0]
wind_from_deg = [0.0]

[[grid]]
tide = ["flood"]
current_speed_kn = [0.5]
wind_speed_kn = [20.0]
wind_from_deg = [270.0]

[randomisation]
seed = 11
lateral_offset_m = 20.0
heading_deg = 3.0
speed_kn = 0.3
max_reaction_delay_s = 10.0
"""


def _campaign_args(run: Path, grid: Path, out: Path) -> list[str]:
    return ["campaign", str(run), "--channel", "porto-sudeste", "--grid", str(grid), "--out", str(out)]


def test_campaign_stops_on_sigint_and_keeps_finished_chunks(tmp_path, autopilot_run):
    grid = tmp_path / "grid.toml"
    grid.write_text(TINY_GRID)
    out = tmp_path / "campaign"
    proc = _navsim(*_campaign_args(autopilot_run, grid, out), "--no-report")
    # a chunk is finished when the manifest lists it (its .npz is written first, then its .json, then the manifest)
    _wait_for(lambda: "0" in _manifest_chunks(out), 180, proc)
    os.kill(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert "rerun the same command to resume" in stderr and "Traceback" not in stderr
    assert "0" in _manifest_chunks(out)
    assert (out / "chunks" / "chunk-0000.json").is_file() and (out / "chunks" / "chunk-0000.npz").is_file()


def _manifest_chunks(out: Path) -> dict:
    """The finished chunks a campaign's manifest lists (none before it is written; it is written atomically)."""
    path = out / "manifest.json"
    return json.loads(path.read_text()).get("chunks", {}) if path.is_file() else {}


def _kill_at_random_moments(args: list[str], moments: list[float], cwd: Path | None = None) -> int:
    """Start the command, SIGKILL it (its whole process group) after each delay; return how many kills hit."""
    hits = 0
    for delay in moments:
        proc = _navsim(*args, cwd=cwd)
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            hits += 1
        proc.communicate()
    return hits


def _data_files(root: Path) -> dict[str, Path]:
    return {str(p.relative_to(root)): p for p in sorted(root.rglob("*")) if p.is_file()
            and p.suffix in (".csv", ".npz", ".json") and ".tmp-" not in p.name}


def _same_table(a: Path, b: Path) -> bool:
    def rows(path):
        lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
        table = list(csv.reader(lines))
        if not table:
            return []
        keep = [i for i, name in enumerate(table[0]) if name not in TIMING_COLUMNS and "wall" not in name]
        return [[row[i] for i in keep if i < len(row)] for row in table]

    return rows(a) == rows(b)


def _same_npz(a: Path, b: Path) -> bool:
    with np.load(a, allow_pickle=False) as x, np.load(b, allow_pickle=False) as y:
        if set(x.files) != set(y.files):
            return False
        return all(np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind == "f") for k in x.files
                   if "wall" not in k and k != "meta_json")


def test_campaign_killed_at_random_moments_completes_with_the_same_outputs(tmp_path, autopilot_run):
    grid = tmp_path / "grid.toml"
    grid.write_text(TINY_GRID)
    reference, killed = tmp_path / "reference", tmp_path / "killed"
    t0 = time.monotonic()
    ok = _navsim(*_campaign_args(autopilot_run, grid, reference))
    _, err = ok.communicate(timeout=600)
    assert ok.returncode == 0, err
    duration = time.monotonic() - t0
    rng = random.Random(20261215)
    # within the first half of the reference's duration: the reference may have compiled kernels the killed runs
    # find cached, so a later kill can come after a killed run has already finished (1 hit of 3, seen under load)
    hits = _kill_at_random_moments(_campaign_args(autopilot_run, grid, killed),
                                   [rng.uniform(0.1, 0.5) * duration for _ in range(3)])
    assert hits >= 2
    final = _navsim(*_campaign_args(autopilot_run, grid, killed))
    _, err = final.communicate(timeout=600)
    assert final.returncode == 0, err
    for name in ("runs.csv", "conditions.csv"):
        assert _same_table(reference / name, killed / name), name
    for name in ("tracks.npz", "envelope.npz"):
        assert _same_npz(reference / name, killed / name), name
    assert (killed / "report.md").is_file()
    assert not list(killed.rglob("*.tmp-*"))


def test_figures_killed_at_random_moments_completes_with_the_same_outputs(tmp_path):
    # fig16 (the evaluated transits of Ape-X DQN seed 0) and fig26 (the autopilot's run): 2 of the quick profile's
    # 8 runs, of two learners, then the evaluation and the drawing, so a kill can land in each stage
    args = lambda name: ["figures", "--profile", "quick", "--only", "fig16,fig26",  # noqa: E731
                         "--runs", str(tmp_path / name / "runs"), "--out", str(tmp_path / name / "figures")]
    t0 = time.monotonic()
    ok = _navsim(*args("reference"))
    _, err = ok.communicate(timeout=900)
    assert ok.returncode == 0, err
    duration = time.monotonic() - t0
    rng = random.Random(15122026)
    # kills within the first half of the reference's duration: the reference also compiled every kernel the figures
    # need for the first time, so a later (cached) run can end before a later kill moment (seen: 1 hit of 3)
    hits = _kill_at_random_moments(args("killed"), [rng.uniform(0.1, 0.5) * duration for _ in range(3)])
    assert hits >= 2
    final = _navsim(*args("killed"))
    _, err = final.communicate(timeout=900)
    assert final.returncode == 0, err
    ref_files = _data_files(tmp_path / "reference" / "figures")
    got_files = _data_files(tmp_path / "killed" / "figures")
    assert set(ref_files) == set(got_files)
    assert {Path(name).stem.split("_")[0] for name in ref_files} >= {"fig16", "fig26", "evaluation"}
    assert sorted(p.name for p in (tmp_path / "reference" / "runs").iterdir()) == ["apex-dqn-s0", "autopilot-s0"]
    def same(path: Path, other: Path) -> bool:
        if "wall_time" in path.name:  # fig27 plots training wall time
            return True
        if path.suffix == ".csv":
            return _same_table(path, other)
        return path.suffix != ".npz" or _same_npz(path, other)

    differ = [name for name, path in ref_files.items() if not same(path, got_files[name])]
    assert not differ
    assert not list((tmp_path / "killed" / "figures").rglob("*.tmp-*"))
    for name in ("metrics.csv",):
        for run in sorted((tmp_path / "reference" / "runs").iterdir()):
            other = tmp_path / "killed" / "runs" / run.name / name
            assert _metrics(run / name) == _metrics(other), run.name


def test_resume_drops_a_metrics_row_that_a_kill_cut_short(tmp_path):
    from algorithms.run_dir import truncate_metrics

    path = tmp_path / "metrics.csv"
    path.write_text("iteration,env_steps,wall_s\n1,100,0.1\n2,200,0.2\n3,300,0.3\n1")  # "1" of a cut "12,..."
    truncate_metrics(path, 2)
    assert path.read_text() == "iteration,env_steps,wall_s\n1,100,0.1\n2,200,0.2\n"


def test_helper_processes_notice_a_parent_killed_with_sigkill(monkeypatch):
    """Ape-X actors and the background evaluator end when the training process is gone (os.getppid changes to
    the reaper), instead of running on as orphans."""
    from algorithms.common.processes import ParentWatch

    watch = ParentWatch()
    assert not watch.parent_gone()
    monkeypatch.setattr(os, "getppid", lambda: watch.parent + 1)
    assert watch.parent_gone()


def test_a_signal_while_a_resume_loads_its_checkpoint_leaves_the_run_as_it_was(tmp_path, monkeypatch):
    from algorithms.trainer import Trainer

    run = tmp_path / "run"
    resolved = resolve_config("q-learning", settings=SIGNAL_SETTINGS, overrides={"steps": 3000, "seed": 3})
    train(resolved, run, quiet=True, stop_after_iterations=2)
    before = {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}
    original = Trainer.resume

    def signalled(self):
        os.kill(os.getpid(), signal.SIGTERM)
        return original(self)

    monkeypatch.setattr(Trainer, "resume", signalled)
    result = CliRunner().invoke(cli, ["train", "--resume", str(run)])
    assert result.exit_code == 130 and "Traceback" not in result.output
    assert f"interrupted before the run continued: {run} is as it was; resume with: navsim train --resume {run}" \
        in result.output
    after = {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}
    assert after == before
