# Scale-out: --shard i/4 over a folder gives the files of one run; --shard auto from Slurm /
# Kubernetes variables; a dask.distributed LocalCluster gives the CLI batch's files byte for byte.
import os
import subprocess

import numpy as np
import pytest

from conftest import write_pgm


@pytest.fixture(scope="module")
def folder(tmp_path_factory, building):
    d = tmp_path_factory.mktemp("images")
    for k in range(9):
        y, x = 30 * (k % 3), 100 + 90 * (k // 3)
        write_pgm(d / f"img{k}.pgm", np.ascontiguousarray(building[y:y + 112, x:x + 136]))
    return d


def run(exe, inputs, out, *flags, env=None, check=True):
    cmd = [str(exe), "detect", str(inputs), "-o", str(out), "--format", "npy", "--device", "cpu", "--threads", "1",
           "-q", *flags]
    return subprocess.run(cmd, check=check, capture_output=True, text=True, env=env)


def files(d):
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())} if d.exists() else {}


@pytest.fixture(scope="module")
def one_run(deeplsd_bin, folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("all")
    run(deeplsd_bin, folder, out)
    got = files(out)
    assert len(got) == 9
    return got


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "JOB_COMPLETION"))}
    env.update(extra)
    return env


def test_shards_union_equals_one_run(deeplsd_bin, folder, one_run, tmp_path):
    union = {}
    for i in range(4):
        out = tmp_path / f"s{i}"
        run(deeplsd_bin, folder, out, "--shard", f"{i}/4")
        part = files(out)
        assert part and not (part.keys() & union.keys())  # disjoint, none empty
        union.update(part)
    assert union == one_run


def test_shard_auto(deeplsd_bin, folder, tmp_path):
    expect = tmp_path / "explicit"
    run(deeplsd_bin, folder, expect, "--shard", "1/4")
    slurm = tmp_path / "slurm"  # --array=1-4: task 2 is shard 1 of 4
    run(deeplsd_bin, folder, slurm, "--shard", "auto",
        env=clean_env(SLURM_ARRAY_TASK_ID="2", SLURM_ARRAY_TASK_MIN="1", SLURM_ARRAY_TASK_MAX="4"))
    k8s = tmp_path / "k8s"
    run(deeplsd_bin, folder, k8s, "--shard", "auto", env=clean_env(JOB_COMPLETION_INDEX="1", JOB_COMPLETIONS="4"))
    assert files(slurm) == files(expect) == files(k8s)
    r = run(deeplsd_bin, folder, tmp_path / "none", "--shard", "auto", env=clean_env(), check=False)
    assert r.returncode == 1 and "SLURM_ARRAY_TASK_ID" in r.stderr and "JOB_COMPLETION_INDEX" in r.stderr


def test_dask_equals_cli_batch(folder, one_run, tmp_path):
    from distributed import Client, LocalCluster

    from deeplsd_vk.dask import detect_files

    images = sorted(str(p) for p in folder.iterdir())
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        outs = detect_files(client, images, str(tmp_path / "dask"), device="cpu", threads=1)
        # Each worker process holds one Detector, reused over its images.
        held = client.run(lambda: len(__import__("deeplsd_vk.dask").dask._DETECTORS))
    assert len(outs) == 9
    assert sorted(held.values()) == [1, 1]
    assert files(tmp_path / "dask") == one_run  # byte for byte
