"""Every subcommand given a bad value: one line on stderr, no traceback, a non-zero exit,
and no work done (nothing written, no trial run)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from attainment_lite import cli

BAD_CALLS = {
    "trial angle 45": (["trial", "--ice", "1", "--angle-deg", "45", "--kp", "0.5", "--ki", "0", "--kd", "0"],
                       r"--angle-deg must be a finite number in \[0, 30\]; got 45.0"),
    "trial angle nan": (["trial", "--ice", "0", "--angle-deg", "nan", "--kp", "0.5", "--ki", "0", "--kd", "0"],
                        "--angle-deg must be a finite number"),
    "trial negative gain": (["trial", "--ice", "0", "--angle-deg", "10", "--kp", "-0.5", "--ki", "0", "--kd", "0"],
                            r"--kp must be a finite number in \[0, 2\]; got -0.5"),
    "trial gain above the schema": (["trial", "--ice", "0", "--angle-deg", "10", "--kp", "0.5", "--ki", "3",
                                     "--kd", "0"], r"--ki must be a finite number in \[0, 0.05\]; got 3.0"),
    "trial negative seed": (["trial", "--ice", "0", "--angle-deg", "10", "--kp", "0.5", "--ki", "0", "--kd", "0",
                             "--seed", "-1"], "--seed must be a non-negative integer; got -1"),
    "sweep n 0": (["sweep", "--n", "0", "--seed", "0", "--out", "{tmp}/x.parquet"], "n must be a positive integer"),
    "sweep negative seed": (["sweep", "--n", "4", "--seed", "-3", "--out", "{tmp}/x.parquet"],
                            "seed must be a non-negative integer"),
    "sweep csv out": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/x.csv"],
                      "--out must end in .parquet or .pq; got 'x.csv'"),
    "sweep out below a file": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/afile/x.parquet"],
                               "which is a file, not a folder"),
    "sweep store is a file": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/x.parquet", "--store",
                               "{tmp}/afile"], "--store .*afile is a file"),
    "sweep n-jobs 0": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/x.parquet", "--n-jobs", "0"],
                       "--n-jobs must be a non-zero integer"),
    "sweep out exists": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/old.parquet"],
                         "--out .*old.parquet exists; pass --force to replace it"),
    "sweep unreachable scheduler": (["sweep", "--n", "4", "--seed", "0", "--out", "{tmp}/x.parquet", "--scheduler",
                                     "tcp://127.0.0.1:9", "--connect-timeout-s", "1"],
                                    "cannot reach the dask scheduler at tcp://127.0.0.1:9"),
    "measure unknown effect": (["measure", "--twin", "gravity=2", "--n", "4", "--seed", "0", "--out",
                                "{tmp}/m.csv"], "unknown effect 'gravity'; the catalogue has ice_friction"),
    "measure effect out of range": (["measure", "--twin", "payload=-5", "--n", "4", "--seed", "0", "--out",
                                     "{tmp}/m.csv"], "effect 'payload'.*must lie in"),
    "measure malformed effects": (["measure", "--twin", "payload:25", "--n", "4", "--seed", "0", "--out",
                                   "{tmp}/m.csv"], "each effect must read name=value"),
    "measure n 0": (["measure", "--n", "0", "--seed", "0", "--out", "{tmp}/m.csv"], "--n must be a positive integer"),
    "measure out xlsx": (["measure", "--n", "4", "--seed", "0", "--out", "{tmp}/m.xlsx"],
                         "--out must end in .csv, .parquet or .pq"),
    "measure out exists": (["measure", "--n", "4", "--seed", "0", "--out", "{tmp}/old.csv"],
                           "--out .*old.csv exists; pass --force to replace it"),
    "measure out read-only, forced": (["measure", "--n", "4", "--seed", "0", "--out", "{tmp}/ro.csv", "--force"],
                                      "--out .*ro.csv exists and is read-only"),
    "measure out is a folder": (["measure", "--n", "4", "--seed", "0", "--out", "{tmp}/adir.csv"],
                                "--out .*adir.csv is a folder"),
    "measure n-jobs 0": (["measure", "--n", "4", "--seed", "0", "--out", "{tmp}/m.csv", "--n-jobs", "0"],
                         "--n-jobs must be a non-zero integer"),
    "diagnose json exists": (["diagnose", "{tmp}/old.csv", "--json", "{tmp}/old.json"],
                             "--json .*old.json exists; pass --force to replace it"),
    "diagnose n-boot below the level (.JSON accepted)": (["diagnose", "{tmp}/old.csv", "--json", "{tmp}/r.JSON",
                                                         "--n-boot", "20"],
                                                        r"--n-boot must be an integer >= 40 \(with fewer the smallest "
                                                        r"p-value"),
    "diagnose n-jobs 0": (["diagnose", "{tmp}/old.csv", "--n-jobs", "0"], "--n-jobs must be a non-zero integer"),
    "diagnose a folder": (["diagnose", "{tmp}/adir.csv"], "adir.csv is a folder; give a trials file"),
    "diagnose semicolons": (["diagnose", "{tmp}/semi.csv"], "semi.csv looks semicolon-separated"),
    "next-trials out exists": (["next-trials", "--start", "--k", "4", "--out", "{tmp}/old.csv"],
                               "--out .*old.csv exists; pass --force to replace it"),
    "predict json exists": (["predict", "--image", "{tmp}/none.png", "--kp", "0.5", "--ki", "0", "--kd", "0",
                             "--json", "{tmp}/old.json"], "--json .*old.json exists; pass --force"),
    "predict json is a folder": (["predict", "--image", "{tmp}/none.png", "--kp", "0.5", "--ki", "0", "--kd", "0",
                                  "--json", "{tmp}/adir.json", "--force"], "--json .*adir.json is a folder"),
    "fix gain named as typed": (["fix", "--ice", "1", "--angle", "10", "--kp", "5", "--ki", "0", "--kd", "0"],
                                r"--kp must be a finite number in \[0, 2\]; got 5.0"),
    "fix angle named as typed": (["fix", "--ice", "1", "--angle", "45", "--kp", "0.5", "--ki", "0", "--kd", "0"],
                                 r"--angle must be a finite number in \[0, 30\]"),
    "fix n-jobs 0 before the search": (["fix", "--ice", "1", "--angle", "13", "--kp", "0.05", "--ki", "0", "--kd",
                                        "0", "--verify", "3", "--n-jobs", "0"], "--n-jobs must be a non-zero integer"),
    "data unknown set": (["data", "sweep400", "nope"], "unknown data set\\(s\\) 'nope'; the committed ones are"),
    "model out not .pt": (["model", "--out", "{tmp}/vae.bin"], "--out must end in .pt"),
}


@pytest.mark.parametrize("case", list(BAD_CALLS))
def test_a_bad_value_is_one_line_and_a_non_zero_exit_before_any_work(case, tmp_path, capsys):
    argv, message = BAD_CALLS[case]
    (tmp_path / "afile").write_text("a file, not a folder")
    for name in ("old.csv", "old.json", "old.parquet", "ro.csv"):
        (tmp_path / name).write_text(f"the user's {name}")
    (tmp_path / "ro.csv").chmod(0o444)
    (tmp_path / "semi.csv").write_text("ice;angle_deg;kp;ki;kd;success\n1;10;0.5;0;0;1\n")
    for name in ("adir.csv", "adir.json"):
        (tmp_path / name).mkdir()
    before = {p.name: (p.stat().st_mode, p.read_text() if p.is_file() else None) for p in tmp_path.iterdir()}
    status = cli.main([a.format(tmp=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert status == 2
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"attainment-lite {argv[0]}: error: ")
    assert re.search(message, err), err
    after = {p.name: (p.stat().st_mode, p.read_text() if p.is_file() else None) for p in tmp_path.iterdir()}
    assert after == before  # nothing written, nothing replaced, no mode changed


def test_debug_shows_the_traceback_of_a_user_error():
    with pytest.raises(ValueError, match="--angle-deg"):
        cli.main(["--debug", "trial", "--ice", "1", "--angle-deg", "45", "--kp", "0.5", "--ki", "0", "--kd", "0"])


def test_the_installed_command_prints_one_line_and_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "attainment_lite.cli", "sweep", "--n", "4", "--seed", "0",
                           "--out", str(tmp_path / "x.csv")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stdout == ""


def test_argparse_mistakes_are_one_usage_error_too(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["trial", "--ice", "2", "--angle-deg", "10", "--kp", "1", "--ki", "0", "--kd", "0"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "invalid choice" in err
