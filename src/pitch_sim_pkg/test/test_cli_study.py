"""``pitch-study``: JSON keys of every subcommand, plots, exit status 2 with one line for bad input."""

import json
import os
import re
import shutil
import subprocess

import pytest

from pitch_sim_pkg.cli.study import main


def run_json(capsys, *argv):
    assert main([*argv, "--format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_measures_json_and_flagged_misprints(capsys):
    rows = run_json(capsys, "measures")
    assert len(rows) == 15
    for k in ("config", "tuning", "ksf", "ksr", "beta", "pm", "psr", "cpsr"):
        assert k in rows[0]
    flagged = {(r["config"], r["tuning"]): r["mismatch"] for r in rows if r["mismatch"]}
    assert flagged == {("I", "S3"): "cpsr (known misprint)", ("III", "S3"): "beta (known misprint)"}
    assert rows[0]["ksf"] == pytest.approx(312.3e3)  # SI: N/m


def test_ride_json_keys_one_case(capsys):
    rows = run_json(capsys, "ride", "--config", "I", "--tuning", "S1", "--road", "medium", "--speed-kmh", "70")
    assert len(rows) == 1
    for k in ("config", "tuning", "road", "speed_kmh", "rms_vertical", "rms_pitch_accel", "dlc_front",
              "dlc_rear", "travel_front", "travel_rear"):
        assert k in rows[0]
    assert rows[0]["speed_kmh"] == 70.0 and rows[0]["road"] == "medium"


def test_ride_time_method_close_to_freq(capsys):
    f = run_json(capsys, "ride", "--config", "II", "--tuning", "S2", "--road", "rough", "--speed-kmh", "50")[0]
    t = run_json(capsys, "ride", "--method", "time", "--record-s", "20", "--config", "II", "--tuning", "S2",
                 "--road", "rough", "--speed-kmh", "50")[0]
    for k in ("rms_vertical", "rms_pitch_accel", "dlc_front", "travel_rear"):
        assert t[k] == pytest.approx(f[k], rel=2e-3)  # measured <= 2.1e-4 (dlc_front)


def test_ride_time_method_takes_the_warmup(capsys):
    from pitch_sim_pkg.core.study import paper_cases, ride_rows

    case = ["--config", "I", "--tuning", "S2", "--road", "rough", "--speed-kmh", "90"]
    (got,) = run_json(capsys, "ride", "--method", "time", "--record-s", "1", "--warmup-s", "0.5", *case)
    (want,) = ride_rows(paper_cases(["I"], ["S2"], ["rough"], [90.0]), "time", record_s=1.0, warmup_s=0.5)
    assert got == want
    (other,) = run_json(capsys, "ride", "--method", "time", "--record-s", "1", *case)  # default 5 s
    assert other["rms_pitch_accel"] != got["rms_pitch_accel"]
    assert main(["ride", "--method", "time", "--warmup-s", "-1"]) == 2


def test_tables_json_keys(capsys):
    rows = run_json(capsys, "tables")
    assert len(rows) == 15
    for k in ("config", "tuning", "nca_vertical", "nca_pitch", "ncd", "ncst"):
        assert k in rows[0]


def test_sweep_and_plots(capsys, tmp_path):
    rows = run_json(capsys, "sweep", "--config", "II", "--points", "7", "--plot", str(tmp_path))
    assert len(rows) == 7 and {"pm", "psr", "cpsr", "nca_vertical", "nca_pitch", "ncd", "ncst"} <= set(rows[0])
    assert (tmp_path / "sweep_config_II.png").stat().st_size > 10000
    assert main(["ride", "--config", "I", "--road", "medium", "--plot", str(tmp_path)]) == 0
    assert (tmp_path / "ride_accel_config_I.png").exists() and (tmp_path / "ride_dlc.png").exists()
    assert main(["measures", "--plot", str(tmp_path)]) == 0
    assert (tmp_path / "measures_fig5.png").exists()


@pytest.mark.parametrize("fmt", ["table", "csv", "markdown"])
def test_other_formats(capsys, fmt):
    assert main(["ride", "--config", "III", "--tuning", "S4", "--road", "A", "--speed-kmh", "30", "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert "rms_vertical" in out and "III" in out


def _one_line_error(capsys, argv, needle):
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert "Traceback" not in err


def test_bad_arguments_exit_2_with_one_line(capsys, tmp_path):
    _one_line_error(capsys, ["ride", "--config", "IV"], "IV")
    _one_line_error(capsys, ["ride", "--speed-kmh", "-5"], "-5")
    _one_line_error(capsys, ["ride", "--road", "gravel"], "gravel")
    _one_line_error(capsys, ["tables", "--format", "xml"], "xml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle:\n  config: I\n  tuning: S1\n  mass: 3\n")
    _one_line_error(capsys, ["ride", "--vehicle", str(bad)], "mass")
    bad.write_text("ms: -3\n")
    _one_line_error(capsys, ["sweep", "--vehicle", str(bad)], "ms")
    _one_line_error(capsys, ["sweep", "--vehicle", str(tmp_path / "none.yaml")], "none.yaml")
    _one_line_error(capsys, ["nosuch"], "nosuch")


def test_vehicle_yaml_changes_the_result(capsys, tmp_path):
    from pitch_sim_pkg.core.params import save_yaml, vehicle

    path = tmp_path / "v.yaml"
    save_yaml(vehicle("I", "S1", wheelbase=6.5), str(path))
    a = run_json(capsys, "ride", "--road", "medium", "--speed-kmh", "70", "--vehicle", str(path))
    b = run_json(capsys, "ride", "--config", "I", "--tuning", "S1", "--road", "medium", "--speed-kmh", "70")
    assert len(a) == 1 and a[0]["rms_pitch_accel"] != pytest.approx(b[0]["rms_pitch_accel"], rel=1e-3)


@pytest.mark.skipif(shutil.which("pitch-study") is None, reason="pitch-study not on PATH (source setup.sh)")
def test_command_runs_by_name_and_no_progress_bar_when_piped():
    env = dict(os.environ)
    r = subprocess.run(["pitch-study", "ride", "--method", "time", "--record-s", "2", "--config", "I",
                        "--tuning", "S1", "--road", "smooth", "--speed-kmh", "30", "--format", "json"],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)[0]["config"] == "I"
    assert r.stderr == ""  # piped stderr: no tqdm bar
    r = subprocess.run(["pitch-study", "ride", "--config", "V"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.skipif(shutil.which("pitch-study") is None, reason="pitch-study not on PATH (source setup.sh)")
def test_progress_bar_on_a_terminal():
    import fcntl
    import pty
    import select
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 0-column pty hides the bar
    proc = subprocess.Popen(["pitch-study", "ride", "--method", "time", "--record-s", "5", "--config", "I",
                             "--tuning", "S1", "--format", "json"], stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    data = b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            data += chunk
        elif proc.poll() is not None:
            break
    out = proc.stdout.read()
    assert proc.wait(timeout=60) == 0
    os.close(master)
    assert b"time-domain study" in data and b"step" in data
    assert json.loads(out)[0]["tuning"] == "S1"  # stdout stays clean JSON


@pytest.mark.parametrize("argv, words", [
    (["ride", "--method", "time", "--record-s", "inf"], r"--record-s inf s is out of range: must be > 0 and finite"),
    (["ride", "--method", "time", "--record-s", "nan"], r"--record-s nan s is out of range"),
    (["tables", "--warmup-s=-inf"], r"--warmup-s -inf s is out of range: must be >= 0 and finite"),
    # a time-domain record that needs more memory than the machine has: refused, limit named
    (["ride", "--method", "time", "--record-s", "1e9"],
     r"--record-s 1e\+09 \+ --warmup-s 5 s is 1e\+12 steps of 1 ms, about .* GiB; this machine has "
     r".* GiB available \(at most \d+ s per case\)"),
])
def test_absurd_record_options_exit_2_with_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and re.search(words, err), err
