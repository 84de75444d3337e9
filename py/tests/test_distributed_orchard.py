"""`python -m fruitcloud.distributed orchard` (issue 19 item 5): the orchard's jobs as Dask tasks
on a LocalCluster of two worker processes give the files of `fruitcloud orchard`, byte for byte
(step folders included; run.json only differs in its times and its output folder), a rerun
reuses every step, and the job API's errors name what is wrong."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

import fruitcloud

# The CI-sized scene of tests/orchard.rs: one tree per row, fewer leaves, a faster platform.
SIM_CONFIG = """[simulate]
[simulate.mtls]
speed_m_s = 2.0
[simulate.scene.canopy]
leaves_per_tree = 4000
top_height_m = 2.6
[simulate.scene.fruit]
counts = [40, 35]
"""


@pytest.fixture(scope="module")
def orchard_sim(tmp_path_factory, fruitcloud_bin):
    """`fruitcloud simulate --rows 2 --trees 1 --seed 9` (2 rows, both sides scanned)."""
    d = tmp_path_factory.mktemp("orchard")
    cfg = d / "sim.toml"
    cfg.write_text(SIM_CONFIG)
    out = d / "O"
    subprocess.run([fruitcloud_bin, "simulate", "--rows", "2", "--trees", "1", "--seed", "9",
                    "--config", str(cfg), "--out", str(out)], check=True, capture_output=True)
    return out / "orchard.toml"


def all_files(out):
    """Every file under `out` but run.json, with its bytes."""
    out = pathlib.Path(out)
    return {str(p.relative_to(out)): p.read_bytes()
            for p in sorted(out.rglob("*")) if p.is_file() and p != out / "run.json"}


def untimed(v):
    """A summary without its wall-clock fields (`seconds`), its output folder and manifest path."""
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if k not in ("seconds", "out_dir", "manifest")}
    if isinstance(v, list):
        return [untimed(x) for x in v]
    return v


def assert_same_files(a, b):
    fa, fb = all_files(a), all_files(b)
    assert sorted(fa) == sorted(fb), "the same files"
    assert any(k.startswith("steps/row_2/detect/") for k in fa)
    for name in fa:
        assert fa[name] == fb[name], f"{name} differs"


def distributed_cli(*args):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "fruitcloud.distributed", *args], capture_output=True,
                          text=True, env=env, timeout=1200)


def test_dask_runner_writes_the_cli_bytes_and_reruns_nothing(orchard_sim, fruitcloud_bin, tmp_path):
    pytest.importorskip("dask.distributed")
    cli_out, dask_out = tmp_path / "cli", tmp_path / "dask"
    # The CLI given the manifest by a relative path, the runner by an absolute one (its workers
    # always get absolute paths): the step files must not depend on it.
    cli = subprocess.run([os.path.abspath(fruitcloud_bin), "orchard", "O/orchard.toml", "-o", str(cli_out), "--json"],
                         check=True, capture_output=True, text=True, cwd=orchard_sim.parent.parent)
    cli_summary = json.loads(cli.stdout)
    assert cli_summary["steps_run"] == 7

    r = distributed_cli("orchard", str(orchard_sim), "-o", str(dask_out), "--workers", "2", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["steps_run"] == 7 and s["steps_reused"] == 0, s
    assert "row_1 done" in r.stderr and "row_2 done" in r.stderr, r.stderr
    assert_same_files(cli_out, dask_out)
    assert untimed(s) == untimed(cli_summary)
    run_json = json.loads((dask_out / "run.json").read_text())
    assert untimed(run_json) == untimed(json.loads((cli_out / "run.json").read_text()))

    # Nothing changed: every step reused, the same bytes.
    again = distributed_cli("orchard", str(orchard_sim), "-o", str(dask_out), "--workers", "2", "--json")
    assert again.returncode == 0, again.stderr
    a = json.loads(again.stdout)
    assert a["steps_run"] == 0 and a["steps_reused"] == 7, a
    assert any("nothing changed" in n for n in a["notes"])
    assert_same_files(cli_out, dask_out)


def test_python_api_and_a_given_client_write_the_same_bytes(orchard_sim, fruitcloud_bin, tmp_path):
    pytest.importorskip("dask.distributed")
    from fruitcloud import distributed

    api_out, client_out = tmp_path / "api", tmp_path / "client"
    s = fruitcloud.orchard(orchard_sim, api_out)
    assert s["steps_run"] == 7 and s["rows"] == 2 and s["detections"] > 10
    done = []
    with distributed.local_client(n_workers=2) as client:
        d = distributed.orchard(orchard_sim, client_out, client=client, on_done=done.append)
    assert sorted(r["row"] for r in done) == ["row_1", "row_2"]
    assert untimed(d) == untimed(s)
    assert_same_files(api_out, client_out)
    # --force through the job API redoes every step, the same bytes.
    f = fruitcloud.orchard(orchard_sim, client_out, force=True)
    assert f["steps_run"] == 7
    assert_same_files(api_out, client_out)


def test_job_api_errors_name_what_is_wrong(orchard_sim, tmp_path):
    jobs = fruitcloud.orchard_plan(orchard_sim)
    assert jobs == [{"row": "row_1", "steps": ["georef", "detect", "canopy"]},
                    {"row": "row_2", "steps": ["georef", "detect", "canopy"]}]
    out = tmp_path / "R"
    with pytest.raises(ValueError, match="no row \"row_9\""):
        fruitcloud.orchard_run_job(orchard_sim, out, {"row": "row_9", "steps": ["georef", "detect", "canopy"]})
    with pytest.raises(ValueError, match="invalid orchard job"):
        fruitcloud.orchard_run_job(orchard_sim, out, {"rows": "row_1"})
    rec = fruitcloud.orchard_run_job(orchard_sim, out, jobs[0])
    assert [s["step"] for s in rec["steps"]] == ["georef", "detect", "canopy"]
    assert not any(s["reused"] for s in rec["steps"])
    # A row without its job's record; then a record whose folders are not in this output folder
    # (a worker that wrote elsewhere).
    with pytest.raises(ValueError, match="row \"row_2\".*exactly one job record, got 0"):
        fruitcloud.orchard_finish(orchard_sim, out, [rec])
    other = dict(rec, row="row_2", steps=[dict(s, row="row_2") for s in rec["steps"]])
    with pytest.raises(ValueError, match="holds no complete step of key"):
        fruitcloud.orchard_finish(orchard_sim, out, [rec, other])
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        fruitcloud.orchard_plan(tmp_path / "nope.toml")
    with pytest.raises(ValueError, match="threads"):
        fruitcloud.orchard(orchard_sim, out, threads=0)
    bad = distributed_cli("orchard", str(tmp_path / "nope.toml"), "-o", str(out))
    assert bad.returncode == 1 and "nope.toml" in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
