"""``python -m mj_manipulator batch``: the subcommand, and Ctrl-C keeping what finished."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
from batch_support import PAIR

from helpers import default_sigint
from mj_manipulator.apps.cli import make_parser
from mj_manipulator.batch.table import read_rows


def test_the_subcommand_parses_and_the_plain_command_is_unchanged():
    args = make_parser().parse_args(
        [
            *("batch", "--scenario", "recycling", "--run", "sort_all", "--seeds", "0:200"),
            *("--workers", "2", "--ray", "--out", "x", "--format", "robomimic", "--kinematic"),
        ]
    )
    assert args.command == "batch" and args.ray == "local" and args.workers == 2
    assert args.seeds == "0:200" and args.format == "robomimic" and args.kinematic
    plain = make_parser().parse_args(["--scenario", "recycling", "--run", "sort_all"])
    assert plain.command is None and plain.run == "sort_all"


def test_bad_seeds_are_an_error(tmp_path, capsys):
    from mj_manipulator.apps.cli import main

    argv = ["batch", "--scenario", PAIR, "--run", "sort_all", "--seeds", "5:1"]
    code = main([*argv, "--out", str(tmp_path)])
    assert code == 2 and "seed" in capsys.readouterr().err


def test_ctrl_c_stops_the_batch_and_keeps_what_finished(tmp_path):
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "mj_manipulator", "batch", "--scenario", PAIR]
    argv += ["--run", "sort_all", "--seeds", "0:12", "--workers", "2", "--kinematic"]
    argv += ["--out", str(out), "--no-progress"]
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
    )
    try:
        deadline = time.time() + 240
        while time.time() < deadline and proc.poll() is None:
            if (out / "runs.jsonl").exists() and read_rows(out / "runs.jsonl"):
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        os.kill(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    rows = read_rows(out / "runs.jsonl")
    assert 1 <= len(rows) < 12
    assert len(pq.read_table(out / "runs.parquet")) == len(rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["runs"] == len(rows)
    assert summary["requested"] == 12
