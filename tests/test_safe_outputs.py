"""Nothing lost, nothing replaced (issue 27, "Loses or replaces files"): a directory navsim did not make is never
emptied or written into, ``--force`` removes only navsim's own names, stale temporaries are removed only after the
directory is accepted, campaign names are plain names, special files and a command's own inputs are never
replaced, and a failed write (a full disk, a read-only directory, a lock path that is a link) is a named one-line
error that leaves the target as it was. Every case compares the directory tree before and after.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import stat
import string
import tempfile
from pathlib import Path

import pytest
import tomllib
from cli_helpers import assert_one_line_error
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import navsim.files
from algorithms import runner
from algorithms.registry import get_learner_class
from algorithms.run_dir import RUN_LAYOUT, check_run_dir, has_checkpoint, prepare_run_dir
from channels.campaign import CampaignFileError, parse_campaign
from cli.main import cli
from navsim.files import (
    MARKER_NAME,
    DirectoryLock,
    OutputError,
    atomic_write_text,
    check_output_file,
)
from navsim.output_dirs import clear_own_files, read_marker, write_marker

TRAIN = ["train", "--algo", "q-learning", "--steps", "2000", "--seed", "1", "--channel", "straight", "--scenarios",
         "calm", "--set", "n_vessels=8", "--set", "eval_scenario=calm", "--set", "eval_every_iterations=1000"]
SUEZMAX = Path(__file__).resolve().parents[1] / "navsim" / "vessels" / "suezmax.toml"
TINY_GRID = """
[campaign]
name = "tiny"
vessels_per_case = 1

[[grid]]
tide = ["ebb"]
current_speed_kn = [0.4]
wind_speed_kn = [20.0]
wind_from_deg = [0.0]
"""


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def tree(root: Path) -> dict[str, tuple[str, str]]:
    """Every entry under ``root`` (links not followed): its kind and its bytes (a file) or target (a link)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            mode = os.lstat(path).st_mode
            if stat.S_ISLNK(mode):
                out[str(path.relative_to(root))] = ("link", os.readlink(path))
            elif stat.S_ISREG(mode):
                out[str(path.relative_to(root))] = ("file", path.read_bytes().hex())
            else:
                out[str(path.relative_to(root))] = (stat.filemode(mode)[0], "")
    return out


def tiny_resolved():
    return runner.resolve_config("q-learning", settings={"n_vessels": "8", "eval_scenario": "calm",
                                                         "eval_every_iterations": "1000"},
                                 overrides={"steps": 2000, "seed": 1, "channel": "straight", "scenarios": ("calm",)})


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory) -> Path:
    """A tiny finished q-learning run (made with the CLI, so meta.json records its command)."""
    out = tmp_path_factory.mktemp("safe") / "run"
    result = invoke(*TRAIN, "--out", out)
    assert result.exit_code == 0, result.output
    return out


# ------------------------------------------------------------------ 1. --force and directories navsim did not make
def test_force_never_empties_a_directory_navsim_did_not_make(tmp_path, trained_run):
    """Reproducer 1: a config.toml beside src/ is not a run directory; with a run's own config.toml copied in, the
    directory still holds what navsim did not write (no marker): refused either way, with or without --force."""
    p = tmp_path / "p"
    (p / "src").mkdir(parents=True)
    (p / "config.toml").write_text('title="x"\n')
    (p / "src" / "main.py").write_text("c\n")
    before = tree(tmp_path)
    for extra in ([], ["--force"]):
        assert_one_line_error(invoke(*TRAIN, "--out", p, *extra), str(p), "navsim did not make it", "src/",
                              "config.toml")
    (p / "config.toml").write_bytes((trained_run / "config.toml").read_bytes())  # looks like a run's
    before = tree(tmp_path)
    assert_one_line_error(invoke(*TRAIN, "--out", p, "--force"), "navsim did not make it", "src/")
    assert tree(tmp_path) == before


def test_a_refused_directory_keeps_its_temporaries(tmp_path):
    """Reproducer 2: the directory is checked before the lock removes anything (and before the lock is created)."""
    d = tmp_path / "d"
    (d / "a").mkdir(parents=True)
    (d / "a" / "b.tmp-5.csv").write_text("x\n")
    (d / "k").write_text("k\n")
    (d / "metrics.tmp-5.csv").write_text("a temporary of a navsim name, in a directory navsim did not make\n")
    before = tree(tmp_path)
    assert_one_line_error(invoke(*TRAIN, "--out", d), str(d), "navsim did not make it")
    assert tree(tmp_path) == before


def test_stale_temporaries_are_removed_only_for_navsim_names_after_the_check(tmp_path):
    out = tmp_path / "run"
    (out / "checkpoints").mkdir(parents=True)
    write_marker(out, RUN_LAYOUT)
    stale = [out / "metrics.tmp-5.csv", out / "checkpoints" / "latest.tmp-5.pt", out / ".navsim-dir.tmp-5.json"]
    kept = [out / "a" / "b.tmp-5.csv", out / "notes.tmp-5.txt", out / "checkpoints" / "mine.tmp-5.txt",
            out / "campaign-x" / "runs.tmp-5.csv", out / f"metrics.tmp-{os.getpid()}.csv"]
    for path in stale + kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("x")
    with DirectoryLock(out, layout=RUN_LAYOUT, check=lambda: check_run_dir(out, force=False)):
        pass
    assert not any(p.exists() for p in stale) and all(p.read_text() == "x" for p in kept)


def test_a_run_that_crashed_before_its_first_checkpoint_starts_again_and_force_keeps_foreign_files(
        tmp_path, monkeypatch):
    """A new run that crashes leaves a directory navsim made and no checkpoint: --resume starts it again from its
    first iteration, and so does a plain rerun (no --force); once it holds checkpoints --force is needed, and
    clears only navsim's names."""
    cls = get_learner_class("q-learning")

    def crash(self, factory):
        raise RuntimeError("crashed in set-up")

    def crashed_run(out: Path) -> Path:
        with monkeypatch.context() as m:
            m.setattr(cls, "setup", crash)
            with pytest.raises(RuntimeError, match="crashed"):
                runner.train(tiny_resolved(), out, quiet=True)
        assert read_marker(out)["kind"] == "run directory" and not has_checkpoint(out)
        assert (out / "config.toml").is_file()
        return out

    resumed = invoke("train", "--resume", crashed_run(tmp_path / "resumed"))
    assert resumed.exit_code == 0, resumed.output
    assert "starts again from its first iteration" in resumed.stderr and has_checkpoint(tmp_path / "resumed")
    out = crashed_run(tmp_path / "run")
    (out / "notes.txt").write_text("mine\n")
    result = invoke(*TRAIN, "--out", out)
    assert result.exit_code == 0, result.output
    assert (out / "checkpoints" / "latest.pt").is_file() and (out / "notes.txt").read_text() == "mine\n"
    assert "kept 1 entries navsim did not write" in result.stderr and "notes.txt" in result.stderr
    before = tree(out)
    assert_one_line_error(invoke(*TRAIN, "--out", out), "exists", "--force")
    assert tree(out) == before
    (out / "checkpoints" / "mine.txt").write_text("also mine\n")
    (out / "campaign-old").mkdir()
    (out / "campaign-old" / "runs.csv").write_text("a campaign's results\n")
    foreign = {k: v for k, v in tree(out).items() if k.split("/")[-1] in ("notes.txt", "mine.txt", "runs.csv")}
    result = invoke(*TRAIN, "--out", out, "--force")
    assert result.exit_code == 0, result.output
    after = tree(out)
    assert all(after[k] == v for k, v in foreign.items())
    assert len((out / "metrics.csv").read_text().splitlines()) == 3  # header and the new run's 2 iterations


#: names a run directory's layout writes (the oracle for the property below, spelled out)
NAVSIM_RUN_NAMES = ("config.toml", "meta.json", "metrics.csv", "vessel.toml", "final_eval.json",
                    "checkpoints/latest.pt", "checkpoints/best.pt", "checkpoints/adopted.pt",
                    "tb/events.out.tfevents.1700000000.host.12.0", "eval/evaluation.csv", "eval/evaluation.json",
                    "eval/evaluation.npz", "metrics.tmp-77.csv", "checkpoints/latest.tmp-77.pt")
_NAME = st.text(string.ascii_letters + string.digits + "._- ", min_size=1, max_size=12)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(foreign=st.lists(st.tuples(st.sampled_from(["", "checkpoints/", "eval/", "tb/", "src/", "campaign-a/"]),
                                  _NAME), max_size=8),
       navsim_names=st.lists(st.sampled_from(NAVSIM_RUN_NAMES), max_size=6, unique=True))
def test_force_removes_navsim_names_only(foreign, navsim_names):
    """In a run directory navsim made, whatever other names it holds, clearing removes exactly navsim's names."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        out.mkdir()
        write_marker(out, RUN_LAYOUT)
        theirs = {f"{folder}user-{name}" for folder, name in foreign}
        for rel in sorted(theirs) + navsim_names:
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_text(rel)
        (out / "checkpoints").mkdir(exist_ok=True)
        (out / "checkpoints" / "latest.pt").write_text("a checkpoint")
        kept = prepare_run_dir(out, force=True)
        assert all((out / rel).read_text() == rel for rel in theirs)
        assert not any((out / rel).exists() for rel in navsim_names + ["checkpoints/latest.pt"])
        assert {str(p.relative_to(out)) for p in kept} >= {rel.split("/")[0] for rel in theirs
                                                          if rel.startswith(("src/", "campaign-a/"))}
        assert read_marker(out)["kind"] == "run directory"


def test_force_refuses_a_directory_of_another_kind(tmp_path):
    from navsim.campaign.storage import CAMPAIGN_LAYOUT

    (tmp_path / "c").mkdir()
    write_marker(tmp_path / "c", CAMPAIGN_LAYOUT)
    (tmp_path / "c" / "runs.csv").write_text("results\n")
    before = tree(tmp_path)
    assert_one_line_error(invoke(*TRAIN, "--out", tmp_path / "c", "--force"), "campaign directory navsim made")
    assert tree(tmp_path) == before


# ------------------------------------------------------------------ 3. names from files
@pytest.mark.parametrize("name", ["x/../../../../victim", "../victim", "..", ".hidden", "a/b", "a\\b", "a\x00b",
                                  "tab\there", " lead", "trail ", "-rf", "x" * 101, "a..b"])
def test_campaign_name_must_be_a_plain_name(name):
    document = tomllib.loads(TINY_GRID)
    document["campaign"]["name"] = name
    with pytest.raises(CampaignFileError, match="campaign.name.*not a plain name"):
        parse_campaign(document, "grid.toml")


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(name=st.text(min_size=1, max_size=30))
def test_an_accepted_campaign_name_stays_one_path_part(name):
    document = tomllib.loads(TINY_GRID)
    document["campaign"]["name"] = name
    try:
        spec = parse_campaign(document, "grid.toml")
    except CampaignFileError:
        return
    part = f"campaign-{spec.name}"
    assert Path(part).parts == (part,) and ".." not in part and "\x00" not in part and "/" not in part


def test_a_campaign_name_cannot_reach_outside(tmp_path, monkeypatch):
    """Reproducer 3, end to end: refused before anything is created anywhere."""
    work = tmp_path / "w" / "a" / "b"
    work.mkdir(parents=True)
    (tmp_path / "victim").mkdir()
    (tmp_path / "victim" / "keep.txt").write_text("keep\n")
    (work / "g.toml").write_text(TINY_GRID.replace('name = "tiny"', 'name = "x/../../../../victim"'))
    monkeypatch.chdir(work)
    before = tree(tmp_path)
    assert_one_line_error(invoke("campaign", "--pilot", "general", "--grid", "g.toml"), "campaign.name",
                          "not a plain name")
    assert tree(tmp_path) == before


# ------------------------------------------------------------------ 4. special files, inputs as outputs
def _special(kind: str, path: Path, tmp: Path) -> None:
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "directory":
        path.mkdir()
    elif kind == "link to a file":
        (tmp / "target.txt").write_text("the link's target\n")
        path.symlink_to(tmp / "target.txt")
    elif kind == "dangling link":
        path.symlink_to(tmp / "nowhere" / "x")
    elif kind == "socket":
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(path))
        server.close()


SPECIAL_KINDS = ("fifo", "directory", "link to a file", "dangling link", "socket")


@pytest.mark.parametrize("kind", SPECIAL_KINDS)
def test_atomic_writes_never_replace_a_special_file(tmp_path, kind):
    target = tmp_path / "out.toml"
    _special(kind, target, tmp_path)
    before = tree(tmp_path)
    with pytest.raises(OutputError, match="not a regular file"):
        atomic_write_text(target, "text")
    assert tree(tmp_path) == before


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(name=st.text(st.characters(exclude_characters="/\x00", exclude_categories=("Cs",)), min_size=1, max_size=40)
       .filter(lambda n: n not in (".", "..") and len(n.encode()) < 200),
       old=st.one_of(st.none(), st.binary(max_size=20)))
def test_an_atomic_write_leaves_exactly_its_file(name, old):
    """Whatever the name (dots, spaces, unicode, a temporary-like name), the directory then holds that one file with
    the new bytes: nothing else is created, and no temporary is left."""
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / name
        if old is not None:
            target.write_bytes(old)
        navsim.files.atomic_write_bytes(target, b"new")
        assert os.listdir(tmp) == [name] and target.read_bytes() == b"new"


def test_a_device_is_refused_without_being_opened():
    for device in ("/dev/null", "/dev/zero"):
        with pytest.raises(OutputError, match="character device"):
            check_output_file(device)


@pytest.fixture(scope="module")
def lonlat_geojson(tmp_path_factory) -> Path:
    from channels.geojson import to_geojson
    from channels.loader import load_channel

    path = tmp_path_factory.mktemp("geo") / "ps.geojson"
    path.write_text(json.dumps(to_geojson(load_channel("porto_sudeste"), coordinates="lonlat")))
    return path


@pytest.mark.parametrize("kind", ["fifo", "link to a file", "dangling link"])
def test_channels_import_refuses_a_special_output(tmp_path, lonlat_geojson, kind):
    target = tmp_path / "f"
    _special(kind, target, tmp_path)
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "import", lonlat_geojson, "--out", target, "--depth-m", "20"),
                          str(target), "not a regular file")
    assert tree(tmp_path) == before


def test_channels_import_field_checks_its_output_before_reading(tmp_path):
    os.mkfifo(tmp_path / "f.npz")
    grid = tmp_path / "grid.npz"
    grid.write_bytes(b"not read: the output is checked first")
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "import-field", grid, "--channel", "porto_sudeste", "--out",
                                 tmp_path / "f.npz"), "FIFO")
    assert_one_line_error(invoke("channels", "import-field", grid, "--channel", "porto_sudeste", "--out", grid),
                          "also an input")
    assert tree(tmp_path) == before


def test_channels_import_never_overwrites_its_input(tmp_path, lonlat_geojson):
    source = tmp_path / "X.geojson"
    source.write_bytes(lonlat_geojson.read_bytes())
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "import", source, "--out", source, "--depth-m", "20"),
                          "also an input")
    (tmp_path / "link.geojson").symlink_to(source)  # the same file by another name
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "import", tmp_path / "link.geojson", "--out", source, "--depth-m",
                                 "20"), "also an input")
    assert tree(tmp_path) == before


# ------------------------------------------------------------------ channels show: format first, atomic writes
@pytest.mark.parametrize("name, fragment", [("x.docx", "'.docx' is not an image format"),
                                            ("x", "no extension"), ("x.TOML", "'.TOML'")])
def test_channels_show_refuses_an_unknown_format_before_drawing(tmp_path, monkeypatch, name, fragment):
    import paper_figures.channel_plot

    def never(*args, **kwargs):
        raise AssertionError("drawn before the format was checked")

    monkeypatch.setattr(paper_figures.channel_plot, "channel_figure", never)
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "show", "straight", "-o", tmp_path / name), fragment, ".png")
    assert tree(tmp_path) == before


def test_channels_show_refuses_special_files_and_its_channel_file(tmp_path):
    os.mkfifo(tmp_path / "f.png")
    channel = tmp_path / "c.toml"
    channel.write_bytes((Path(__file__).resolve().parents[1] / "channels" / "data" / "straight.toml").read_bytes())
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "show", "straight", "-o", tmp_path / "f.png"), "FIFO")
    assert_one_line_error(invoke("channels", "show", channel, "-o", tmp_path / "ok.png", "--geojson-local",
                                 channel), "also an input")
    assert tree(tmp_path) == before


@pytest.mark.parametrize("failing", [".png", ".json"])
def test_a_full_disk_leaves_the_previous_files_whole(tmp_path, monkeypatch, failing):
    """Reproducer 4: on a full disk, show's PNG and GeoJSON are left as they were (a named error, no temporary)."""
    png, geo = tmp_path / "c.png", tmp_path / "c.json"
    assert invoke("channels", "show", "straight", "-o", png, "--geojson-local", geo).exit_code == 0
    before = tree(tmp_path)
    real = os.replace

    def full(src, dst, *args, **kwargs):
        if str(dst).endswith(failing):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(navsim.files.os, "replace", full)
    line = assert_one_line_error(invoke("channels", "show", "straight", "-o", png, "--geojson-local", geo),
                                 "No space left on device")
    target = png if failing == ".png" else geo
    assert str(target) in line
    monkeypatch.undo()
    after = tree(tmp_path)
    assert after[target.name] == before[target.name] and set(after) == set(before)  # no temporary left


# ------------------------------------------------------------------ failed writes and the lock
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_a_failed_write_in_a_run_directory_is_a_named_error(tmp_path, monkeypatch, code):
    real = os.replace

    def failing(src, dst, *args, **kwargs):
        if Path(dst).name == "config.toml":
            raise OSError(code, os.strerror(code))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(navsim.files.os, "replace", failing)
    out = tmp_path / "run"
    line = assert_one_line_error(invoke(*TRAIN, "--out", out), str(out / "config.toml"), os.strerror(code))
    assert errno.errorcode[code] in line
    assert not (out / "config.toml").exists() and not [p for p in tree(tmp_path) if ".tmp-" in p]


def test_a_read_only_run_directory_is_a_named_error(tmp_path, monkeypatch):
    """Tests run as root (which ignores permissions): the lock file's creation fails as on a read-only mount."""
    import filelock

    def read_only(self, *args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), self.lock_file)

    monkeypatch.setattr(filelock.FileLock, "acquire", read_only)
    (tmp_path / "run").mkdir()
    before = tree(tmp_path)
    assert_one_line_error(invoke(*TRAIN, "--out", tmp_path / "run"), ".navsim.lock", "Read-only file system")
    assert tree(tmp_path) == before


def test_a_write_that_fails_while_training_is_a_named_error(tmp_path, monkeypatch):
    from algorithms.trainer import Trainer

    def full(self):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.metrics_path))

    monkeypatch.setattr(Trainer, "_open_outputs", full)
    assert_one_line_error(invoke(*TRAIN, "--out", tmp_path / "run"), "metrics.csv", "No space left on device",
                          "--resume")


@pytest.mark.parametrize("target", ["missing", "file"])
def test_a_lock_path_that_is_a_link_is_refused(tmp_path, target):
    d = tmp_path / "d"
    d.mkdir()
    victim = tmp_path / "victim.txt"
    if target == "file":
        victim.write_text("keep\n")
    (d / ".navsim.lock").symlink_to(victim)
    before = tree(tmp_path)
    assert_one_line_error(invoke(*TRAIN, "--out", d), ".navsim.lock", "symbolic link")
    assert tree(tmp_path) == before


# ------------------------------------------------------------------ pilots export
def test_pilots_export_refuses_its_run_directory_as_output(trained_run):
    before = tree(trained_run)
    for extra in ([], ["--force"]):
        assert_one_line_error(invoke("pilots", "export", trained_run, "--name", "p", "--out", trained_run,
                                     "--checkpoint", "latest", *extra), "also an input")
    assert tree(trained_run) == before


def test_pilots_export_replaces_only_a_pilot_folder(tmp_path, trained_run, monkeypatch):
    import torch

    # tabular Q-learning has no policy export of its own: weights stand in for one (the folder is what is tested)
    monkeypatch.setattr(get_learner_class("q-learning"), "policy_state", lambda self: {"w": torch.zeros(2)})
    foreign = tmp_path / "docs"
    foreign.mkdir()
    (foreign / "pilot.toml").write_text("not a pilot\n")
    (foreign / "notes.md").write_text("mine\n")
    before = tree(tmp_path)
    assert_one_line_error(invoke("pilots", "export", trained_run, "--name", "p", "--out", foreign, "--checkpoint",
                                 "latest", "--force"), "not a pilot folder navsim made")
    assert tree(tmp_path) == before
    pilot = tmp_path / "pilot"
    args = ["pilots", "export", trained_run, "--name", "p", "--out", pilot, "--checkpoint", "latest"]
    assert invoke(*args).exit_code == 0
    assert read_marker(pilot)["kind"] == "pilot folder"
    assert_one_line_error(invoke(*args), "not empty; pass --force")
    (pilot / "vessel.toml").write_text("a stale copy\n")  # navsim's name: a run without a vessel file has none
    (pilot / "README.md").write_text("mine\n")
    result = invoke(*args, "--force")
    assert result.exit_code == 0, result.output
    assert (pilot / "README.md").read_text() == "mine\n" and not (pilot / "vessel.toml").exists()
    assert "README.md" in result.stderr


# ------------------------------------------------------------------ campaign directories and chunks
def _campaign(tmp_path):
    from channels.loader import load_channel
    from navsim.campaign import storage

    spec = parse_campaign(tomllib.loads(TINY_GRID), "grid.toml")
    channel = load_channel("straight")
    return storage, spec, channel, storage.campaign_key(spec, channel, "policy")


def test_campaign_force_only_over_a_campaign_directory_navsim_made(tmp_path):
    storage, spec, channel, key = _campaign(tmp_path)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "runs.csv").write_text("someone's table\n")
    before = tree(tmp_path)
    for force in (False, True):
        with pytest.raises(CampaignFileError, match="not a campaign directory"):
            storage.check_campaign_dir(foreign)
        with pytest.raises(CampaignFileError, match="not a campaign directory"):
            storage._open_manifest(foreign, key, spec, channel, "policy", force)
    assert tree(tmp_path) == before
    own = tmp_path / "own"
    storage._open_manifest(own, "another key", spec, channel, "policy", False)
    (own / "chunks").mkdir()
    (own / "chunks" / "chunk-0000.json").write_text("[]")
    (own / "campaign_success.png").write_text("png")
    (own / "notes.md").write_text("mine\n")
    with pytest.raises(CampaignFileError, match="another campaign"):
        storage._open_manifest(own, key, spec, channel, "policy", False)
    manifest = storage._open_manifest(own, key, spec, channel, "policy", True)
    assert manifest["key"] == key and (own / "notes.md").read_text() == "mine\n"
    assert not (own / "chunks").exists() and not (own / "campaign_success.png").exists()
    assert read_marker(own)["kind"] == "campaign directory"


def test_a_campaign_directory_from_before_the_marker(tmp_path):
    """A manifest made before the marker: resumed as it is (other files and all); --force only when it holds
    nothing but a campaign's files."""
    storage, spec, channel, key = _campaign(tmp_path)
    old = tmp_path / "old"
    storage._open_manifest(old, key, spec, channel, "policy", False)
    (old / MARKER_NAME).unlink()
    (old / "notes.md").write_text("mine\n")
    before = tree(tmp_path)
    with pytest.raises(CampaignFileError, match="refusing to --force.*notes.md"):
        storage._open_manifest(old, "another key", spec, channel, "policy", True)
    assert tree(tmp_path) == before
    assert storage._open_manifest(old, key, spec, channel, "policy", False)["key"] == key  # resumed
    assert read_marker(old)["kind"] == "campaign directory" and (old / "notes.md").read_text() == "mine\n"
    (old / "notes.md").unlink()
    (old / MARKER_NAME).unlink()
    assert storage._open_manifest(old, "another key", spec, channel, "policy", True)["key"] == "another key"


def test_campaign_refuses_a_run_directory_as_output(trained_run):
    storage, spec, channel, key = _campaign(None)
    before = tree(trained_run)
    with pytest.raises(CampaignFileError, match="run directory navsim made"):
        storage._open_manifest(trained_run, key, spec, channel, "policy", True)
    assert tree(trained_run) == before


def _chunk_dir(tmp_path):
    import numpy as np

    storage, spec, channel, key = _campaign(tmp_path)
    numbers = {c: 0.5 for c in storage.RUN_COLUMNS}
    rows = [numbers | {"condition": "E04 w20/000", "tide": "ebb", "reason": "channel_end", "min_margin_side": "port",
                       "condition_index": 0, "run": r, "seed": 1, "rudder_changes": 3, "limited_steps": 0}
            | {c: True for c in storage._BOOL_COLUMNS} for r in range(2)]
    tracks = [np.full((3, len(storage.TRACK_COLUMNS)), 1.0, np.float32) for _ in rows]
    out = tmp_path / "c"
    out.mkdir()
    storage._write_chunk(out, 0, storage._ChunkOutput(rows, np.zeros((2, 4, 2), np.float32), tracks, 1.0))
    manifest = {"key": key, "chunks": {"0": {"runs": 2, "sim_wall_s": 1.0}}}
    return storage, out, manifest


@pytest.mark.parametrize("column, value", [("min_margin_distance_m", "oops"), ("fraction_reached", None),
                                           ("success", "oops"), ("run", [1]), ("tide", {"a": 1}),
                                           ("rudder_changes", "3")])
def test_a_chunk_cell_of_the_wrong_type_is_a_damaged_chunk(tmp_path, column, value):
    """A chunk JSON value "oops" where a number belongs: not done (the rerun computes it again), and loading it is a
    named error naming the chunk file, the row and the column."""
    storage, out, manifest = _chunk_dir(tmp_path)
    assert storage._chunk_done(out, manifest, 0) is True
    path = out / "chunks" / "chunk-0000.json"
    rows = json.loads(path.read_text())
    rows[1][column] = value
    path.write_text(json.dumps(rows))
    assert storage._chunk_done(out, manifest, 0) is False
    with pytest.raises(CampaignFileError, match=f"chunk-0000.json: chunk 0: damaged, row 1 {column}"):
        storage._load_chunks(out, 1)


# ------------------------------------------------------------------ figures, generated channels, vessel files
def test_figures_refuse_a_directory_navsim_did_not_make_before_training(tmp_path, monkeypatch):
    import paper_figures.figures as figures

    out = tmp_path / "docs"
    out.mkdir()
    (out / "README.md").write_text("my project's README\n")
    before = tree(tmp_path)

    def never(*args, **kwargs):
        raise AssertionError("trained before the figures directory was checked")

    monkeypatch.setattr(figures, "train_missing", never)
    with pytest.raises(figures.FiguresError, match="navsim did not make it.*README.md"):
        figures.make_figures("quick", runs_dir=tmp_path / "runs", out_dir=out, only="fig05", log=lambda s: None)
    assert tree(tmp_path) == before
    legacy = tmp_path / "legacy"  # figures made before the marker: only the figures' names
    legacy.mkdir()
    for name in ("fig05_partitions.png", "fig05_partitions.npz", "README.md", "evaluation.json"):
        (legacy / name).write_text("x")
    figures.check_figures_dir(legacy)
    (legacy / "notes.txt").write_text("mine\n")
    with pytest.raises(figures.FiguresError, match="notes.txt"):
        figures.check_figures_dir(legacy)


def test_channels_generate_refuses_a_directory_navsim_did_not_make(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "gen-s0-0000.toml").write_text("my own channel\n")
    (out / "notes.txt").write_text("mine\n")
    before = tree(tmp_path)
    assert_one_line_error(invoke("channels", "generate", "--count", "1", "--out", out), "navsim did not make it")
    assert tree(tmp_path) == before


def test_channels_generate_accepts_its_own_directories(tmp_path):
    from cli.channels import _generated_layout, check_generated_dir

    legacy = tmp_path / "legacy"  # written before the marker: generated.json says what it is
    legacy.mkdir()
    (legacy / "gen-s0-0000.toml").write_text("x")
    (legacy / "generated.json").write_text(json.dumps({"seed": 0, "channels": []}))
    check_generated_dir(legacy)
    (legacy / "notes.txt").write_text("mine\n")
    with pytest.raises(OutputError, match="notes.txt"):
        check_generated_dir(legacy)
    write_marker(legacy, _generated_layout())  # marked: navsim's, whatever else it holds
    check_generated_dir(legacy)


def test_vessels_new_refuses_special_files_and_its_input(tmp_path):
    like = tmp_path / "ship.toml"
    like.write_bytes(SUEZMAX.read_bytes())
    os.mkfifo(tmp_path / "f.toml")
    before = tree(tmp_path)
    assert_one_line_error(invoke("vessels", "new", "--name", "x", "--like", like, "--out", like, "--force"),
                          "also an input")
    assert_one_line_error(invoke("vessels", "new", "--name", "x", "--like", "kcs", "--out", tmp_path / "f.toml",
                                 "--force"), "FIFO")
    assert tree(tmp_path) == before
    assert invoke("vessels", "new", "--name", "x", "--like", "kcs", "--out", tmp_path / "new.toml").exit_code == 0
    assert not [p for p in tree(tmp_path) if ".tmp" in p]


# ------------------------------------------------------------------ the marker and clearing, directly
def test_clearing_keeps_the_lock_and_the_marker_and_follows_no_link(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    write_marker(out, RUN_LAYOUT)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "latest.pt").write_text("not in the run\n")
    (out / "checkpoints").symlink_to(outside)  # a link where navsim's folder belongs is not entered
    (out / "metrics.csv").symlink_to(outside / "latest.pt")  # a link of navsim's name: the link goes, not its target
    (out / ".navsim.lock").write_text("")
    kept = clear_own_files(out, RUN_LAYOUT)
    assert (outside / "latest.pt").read_text() == "not in the run\n"
    assert not (out / "metrics.csv").is_symlink() and (out / "checkpoints").is_symlink()
    assert [p.name for p in kept] == ["checkpoints"]
    assert (out / ".navsim.lock").exists() and (out / MARKER_NAME).exists()


@pytest.mark.parametrize("args", [
    ("maneuver", "turning-circle", "--plot", "{out}"),
    ("maneuver", "zigzag", "--plot", "{out}"),
    ("simulate", "--out", "{out}"),
    ("evaluate", "--pilot", "general", "--channel", "straight", "--scenarios", "calm", "--plot", "{out}"),
    ("bench", "generalization", "--plot", "{out}"),
], ids=["turning-circle", "zigzag", "simulate", "evaluate", "bench-generalization"])
def test_a_plot_matplotlib_cannot_write_is_refused_before_any_work(tmp_path, monkeypatch, args):
    monkeypatch.chdir(tmp_path)
    before = tree(tmp_path)
    result = invoke(*[a.format(out=tmp_path / "tracks.docx") for a in args])
    assert_one_line_error(result, "tracks.docx", "not an image format matplotlib writes")
    assert tree(tmp_path) == before
