"""``navsim campaign --backend ray`` on a local Ray instance with 2 CPUs (skipped where Ray is not installed): the
same files as a local run, a killed task retried, resume across backends, the CLI options; ``--arch cuda``
without a GPU."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

ray = pytest.importorskip("ray")

from cli_helpers import assert_one_line_error  # noqa: E402
from test_campaign import TINY as CAMPAIGN_TINY  # noqa: E402

from algorithms.runner import load_policy  # noqa: E402
from channels.campaign import load_campaign  # noqa: E402
from cli.campaign import PolicyFactory  # noqa: E402
from cli.campaign import campaign as campaign_cmd  # noqa: E402
from navsim.campaign import run_campaign  # noqa: E402
from navsim.runtime import cuda_available  # noqa: E402

pytestmark = pytest.mark.ray

#: two conditions x 3 runs, one condition per chunk: two chunks, two Ray tasks (test_campaign's, with delays)
TINY = CAMPAIGN_TINY + "max_reaction_delay_s = 20.0\n"

TABLES = ("runs.csv", "conditions.csv")
ARRAYS = ("tracks.npz", "envelope.npz")


@pytest.fixture(scope="module")
def local_ray():
    # the Ray workers import this module (KillOnFirstCall is pickled by reference)
    tests_dir = str(Path(__file__).parent)
    path = os.pathsep.join(p for p in (tests_dir, os.environ.get("PYTHONPATH", "")) if p)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    path = tmp_path_factory.mktemp("ray-grid") / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def local_result(grid, autopilot_run, tmp_path_factory):
    """The campaign sailed by the local backend as the CLI sails it (one learner, reset before each chunk): the
    reference every Ray run (a fresh learner per task) must equal."""
    out = tmp_path_factory.mktemp("ray-local") / "out"
    learner, _ = load_policy(autopilot_run)
    result = run_campaign(load_campaign(grid), lambda obs: learner.act(obs, explore=False), channel="porto-sudeste",
                          out_dir=out, reset_policy=learner.reset_state)
    assert result.chunks_run == 2 and result.n_runs == 6
    return out


@dataclass(frozen=True)
class KillOnFirstCall:
    """A policy factory whose first call (over all processes) kills its own Ray worker: the marker file says it
    happened, so the retried task goes on."""

    factory: PolicyFactory
    marker: str

    def __call__(self):
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return self.factory()
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        os._exit(1)


def _assert_same_outputs(out: Path, reference: Path) -> None:
    for name in TABLES:
        assert (out / name).read_text() == (reference / name).read_text(), name
    for name in ARRAYS:
        a, b = np.load(out / name), np.load(reference / name)
        assert set(a.files) == set(b.files), name
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{name}:{key}")
    for c in range(2):
        chunk = f"chunks/chunk-{c:04d}.json"
        assert (out / chunk).read_text() == (reference / chunk).read_text(), chunk
    manifest, expected = json.loads((out / "manifest.json").read_text()), \
        json.loads((reference / "manifest.json").read_text())
    assert manifest["key"] == expected["key"]  # the resume key does not depend on the backend
    assert {c: {k: v for k, v in e.items() if k != "sim_wall_s"} for c, e in manifest["chunks"].items()} == \
        {c: {k: v for k, v in e.items() if k != "sim_wall_s"} for c, e in expected["chunks"].items()}


def test_ray_backend_writes_the_local_runs_files(local_ray, grid, autopilot_run, local_result, tmp_path):
    out = tmp_path / "ray"
    result = run_campaign(load_campaign(grid), None, policy_factory=PolicyFactory(str(autopilot_run), None, None),
                          channel="porto-sudeste", out_dir=out, backend="ray")
    assert (result.chunks_run, result.chunks_skipped, result.n_runs) == (2, 0, 6)
    _assert_same_outputs(out, local_result)
    assert ray.is_initialized()  # a Ray the caller started is left running


def test_a_killed_task_is_retried_and_gives_the_same_results(local_ray, grid, autopilot_run, local_result, tmp_path):
    marker = tmp_path / "killed"
    factory = KillOnFirstCall(PolicyFactory(str(autopilot_run), None, None), str(marker))
    out = tmp_path / "ray"
    result = run_campaign(load_campaign(grid), None, policy_factory=factory, channel="porto-sudeste", out_dir=out,
                          backend="ray")
    assert marker.is_file() and int(marker.read_text()) != os.getpid()  # a worker died ...
    assert result.chunks_run == 2  # ... and its chunk was run again
    _assert_same_outputs(out, local_result)


def test_an_interrupted_ray_campaign_resumes_locally(local_ray, grid, autopilot_run, local_result, tmp_path):
    spec, factory, out = load_campaign(grid), PolicyFactory(str(autopilot_run), None, None), tmp_path / "mixed"
    first = run_campaign(spec, None, policy_factory=factory, channel="porto-sudeste", out_dir=out, backend="ray",
                         max_chunks=1)
    assert first.chunks_run == 1 and not (out / "runs.csv").exists()
    rest = run_campaign(spec, None, policy_factory=factory, channel="porto-sudeste", out_dir=out)
    assert (rest.chunks_run, rest.chunks_skipped) == (1, 1)
    _assert_same_outputs(out, local_result)
    again = run_campaign(spec, None, policy_factory=factory, channel="porto-sudeste", out_dir=out, backend="ray")
    assert (again.chunks_run, again.chunks_skipped) == (0, 2)  # all done: no task is submitted


def test_cli_backend_ray_and_its_option_errors(local_ray, grid, autopilot_run, tmp_path):
    out = tmp_path / "cli"
    base = [str(autopilot_run), "--channel", "porto-sudeste", "--grid", str(grid), "--no-report"]
    result = CliRunner().invoke(campaign_cmd, [*base, "--out", str(out), "--backend", "ray", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output[result.output.index("{"):])
    assert data["runs"] == 6 and data["chunks_run"] == 2
    rerun = CliRunner().invoke(campaign_cmd, [*base, "--out", str(out)])  # the local backend resumes it: all done
    assert rerun.exit_code == 0 and "2 skipped" in rerun.output

    runner = CliRunner()
    bad = runner.invoke(campaign_cmd, [*base, "--out", str(tmp_path / "bad"), "--backend", "dask"])
    assert bad.exit_code == 2 and "'dask' is not one of 'local', 'ray'" in bad.output
    assert_one_line_error(runner.invoke(campaign_cmd, [*base, "--out", str(tmp_path / "bad"), "--ray-address",
                                                       "auto"]), "--ray-address", "needs --backend ray")
    if not cuda_available():
        assert_one_line_error(runner.invoke(campaign_cmd, [*base, "--out", str(tmp_path / "gpu"), "--backend", "ray",
                                                           "--arch", "cuda"]), "the Ray cluster has no GPU",
                              "--arch cpu")


def test_arch_cuda_without_a_gpu_is_one_clear_line(grid, autopilot_run, tmp_path):
    if cuda_available():
        pytest.skip("this machine has a CUDA GPU: --arch cuda runs")
    # a new process: the test process's Taichi runtime is initialised once, on the CPU
    proc = subprocess.run([sys.executable, "-m", "cli.main", "campaign", str(autopilot_run), "--channel",
                           "porto-sudeste", "--grid", str(grid), "--out", str(tmp_path / "cuda"), "--arch", "cuda"],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "CI": "true"})
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert errors == ["error: arch 'cuda' was requested but no CUDA GPU or CUDA driver was found on this machine; "
                      "use --arch cpu (or NAVSIM_ARCH=cpu)"], proc.stderr
    assert "Traceback" not in proc.stderr and "libcuda" not in proc.stderr
    assert not (tmp_path / "cuda").exists()  # nothing was built
