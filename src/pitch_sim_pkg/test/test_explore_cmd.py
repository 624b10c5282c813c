"""``pitch-study explore`` (cli/explore_cmd.py) end to end, in-process (--scheduler none; the
engines are compared in test_engine.py): the paper's S1–S5 reproduce ``pitch-study tables``,
the JSON document, an exact front, Parquet and plots, and the bad inputs of issue 14 part 6;
the --refine refinement, serially and on the embedded cluster, and its bad values."""

import json
import re
import socket
import time

import numpy as np
import pytest

from pitch_sim_pkg.cli.study import main
from pitch_sim_pkg.core.params import TUNINGS, TUNING_NAMES

NORMALIZED = ("nca_vertical", "nca_pitch", "ncd", "ncst")


def _run(capsys, *argv):
    code = main(["explore", "--scheduler", "none", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def paper_points(tmp_path):
    p = tmp_path / "s1_s5.csv"
    p.write_text("ksf,ksr\n" + "".join(f"{a!r},{b!r}\n" for a, b in (TUNINGS["I"][t] for t in TUNING_NAMES)))
    return str(p)


def _space(tmp_path, text):
    p = tmp_path / "space.yaml"
    p.write_text(text)
    return str(p)


def test_paper_points_reproduce_tables(capsys, paper_points):
    code, out, _ = _run(capsys, "--config", "I", "--points", paper_points, "--format", "json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"vehicle", "points", "front", "recommended", "engine"}
    assert main(["tables", "--format", "json"]) == 0
    tables = {r["tuning"]: r for r in json.loads(capsys.readouterr().out) if r["config"] == "I"}
    for t, pt in zip(TUNING_NAMES, doc["points"]):
        assert (pt["ksf"], pt["ksr"]) == TUNINGS["I"][t]
        for k in NORMALIZED + ("pm", "psr", "cpsr"):
            assert pt[k] == pytest.approx(tables[t][k], rel=1e-9, abs=1e-12), (t, k)
    for k in ("ksf", "ksr", "csf", "csr", "pm", "psr", "cpsr") + NORMALIZED:
        assert k in doc["recommended"]
    assert doc["engine"]["scheduler"] == "none" and doc["engine"]["cases"] == 6


@pytest.mark.parametrize("constraint", [None, "ncst < 1.03"])
def test_front_exact(capsys, tmp_path, constraint):
    """No front point is dominated by an evaluated point (a feasible one, under a constraint);
    every other feasible point is dominated by a front point."""
    text = "space: {pm: [-0.25, 0.3], kb: [7.0e5, 1.1e6]}\nobjectives: [nca_pitch, ncd]\n"
    if constraint:
        text += f"constraints: ['{constraint}']\n"
    code, out, _ = _run(capsys, "--config", "I", "--space", _space(tmp_path, text), "--samples", "48",
                        "--format", "json")
    assert code == 0
    doc = json.loads(out)
    pts = doc["points"]
    F = np.array([[p["nca_pitch"], p["ncd"]] for p in pts])
    feas = [i for i, p in enumerate(pts) if p["feasible"]]
    if constraint:
        assert 0 < len(feas) < len(pts)  # the constraint bites
        assert all(p["feasible"] == (p["ncst"] < 1.03) for p in pts)
    else:
        assert len(feas) == len(pts)
    front = [i for i, p in enumerate(pts) if p["on_front"]]
    assert [p["ksf"] for p in doc["front"]] == [pts[i]["ksf"] for i in front]
    dom = lambda a, b: bool(np.all(F[a] <= F[b]) and np.any(F[a] < F[b]))  # noqa: E731
    for i in front:
        assert i in feas and not any(dom(j, i) for j in feas)
    for i in set(feas) - set(front):
        assert any(dom(j, i) for j in front)
    assert doc["recommended"]["on_front"]


def test_parquet_and_plots(capsys, tmp_path, paper_points):
    import pyarrow.parquet as pq

    out = tmp_path / "r.parquet"
    code, _, err = _run(capsys, "--config", "I", "--points", paper_points, "--quiet", "--out", str(out),
                        "--plot", str(tmp_path / "fig"))
    assert code == 0
    table = pq.read_table(str(out)).to_pylist()
    assert [r["ksf"] for r in table] == [TUNINGS["I"][t][0] for t in TUNING_NAMES]
    for name in ("explore_front.png", "explore_vs_pm.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 10_000
        assert name in err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("space,extra,match", [
    (None, [], "design space is empty"),
    ("space: {ksf: [5.0e5, 1.0e5], ksr: [1.0e5, 2.0e5]}\n", [], "is empty: low must be <= high"),
    ("space: {ksf: [1.0e5, .inf], ksr: [1.0e5, 2.0e5]}\n", [], "unbounded"),
    ("space: {pm: [-0.1, 0.5], kb: 9.0e5}\n", [], "outside the PM bounds .* upper bound 0.347"),
    ("space: {ksf: [1.0e5, 2.0e5], ksr: [5.0e5, 6.0e5]}\n", ["--objectives", "comfort"], "unknown objective 'comfort'"),
    ("space: {ksf: [1.0e5, 2.0e5], ksr: [5.0e5, 6.0e5]}\n", ["--samples", "0"], "samples = 0"),
    ("space: {ksf: [1.0e5, 2.0e5], ksr: [5.0e5, 6.0e5]}\n", ["--weights", "ncd=-1"], "weight ncd"),
])
def test_bad_inputs_exit_2_one_line(capsys, tmp_path, space, extra, match):
    args = ["--config", "I"] + (["--space", _space(tmp_path, space)] if space else []) + extra
    code, out, err = _run(capsys, *args)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("pitch-study: error: ")
    assert re.search(match, err), err
    assert "Traceback" not in err


def test_no_feasible_point_prints_least_violating(capsys, tmp_path):
    space = _space(tmp_path, "space: {ksf: [1.0e5, 4.0e5], ksr: [5.0e5, 7.0e5]}\nconstraints: ['ncd < 0.5']\n")
    code, out, err = _run(capsys, "--config", "I", "--space", space, "--samples", "8")
    assert code == 2 and err.count("\n") == 1
    assert "no point satisfies the constraints ncd < 0.5 (8 evaluated)" in err
    assert "least-violating" in out and out.count("\n") >= 5


def test_unreachable_scheduler_bounded(capsys, paper_points):
    t0 = time.monotonic()
    code = main(["explore", "--config", "I", "--points", paper_points,
                 "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--scheduler-timeout", "1.5"])
    err = capsys.readouterr().err
    assert code == 2 and "unreachable within 1.5 s" in err and err.count("\n") == 1
    assert time.monotonic() - t0 < 10.0


REFINE_SPACE = ("space: {ksf: [150.0e3, 500.0e3], ksr: [400.0e3, 800.0e3]}\n"
                "ride: {roads: [medium], speeds_kmh: [60]}\nobjectives: [nca_pitch, ncd]\n")


def test_refine_serial_equals_embedded_cluster_and_improves(capsys, tmp_path):
    """8 Sobol designs, then 2 generations of 5 (the first from the sample's best 5: no new
    case); --batch-size 2 spreads a generation over several tasks. One engine map per
    generation; the same points, front and recommendation on both engines."""
    argv = ["--config", "I", "--space", _space(tmp_path, REFINE_SPACE), "--samples", "8",
            "--refine", "2", "--refine-popsize", "5", "--batch-size", "2", "--format", "json"]
    code, out, _ = _run(capsys, *argv)
    assert code == 0
    serial = json.loads(out)
    assert main(["explore", "--scheduler", "local", "--workers", "2", *argv]) == 0
    cluster = json.loads(capsys.readouterr().out)
    ref = serial["refine"]
    assert (ref["generations"], ref["popsize"], ref["evaluations"]) == (2, 5, 10)
    pts = serial["points"]
    assert [p["source"] for p in pts] == ["sample"] * 8 + ["refine"] * 10
    assert serial["engine"]["maps"] == 3 and serial["engine"]["cases"] == 9 + 10
    assert cluster["engine"]["scheduler"] == "local" and cluster["engine"]["workers"] == 2
    for key in ("points", "front", "recommended", "refine"):
        assert serial[key] == cluster[key], key
    sample_best = min(p["score"] for p in pts[:8])
    assert ref["sample_best_score"] == sample_best
    assert min(p["score"] for p in pts[8:]) < sample_best  # the refinement found a better design
    assert ref["best"]["source"] == "refine" and ref["best"]["score"] == min(p["score"] for p in pts)
    assert ref["best"]["on_front"]  # the front is computed over all points


@pytest.mark.parametrize("extra,match", [
    (["--refine", "-1"], r"argument --refine: refine = -1 is out of range: must be in \[0, 10000\]"),
    (["--refine", "nan"], "argument --refine: refine = 'nan' is not an integer; must be in \\[0, 10000\\]"),
    (["--refine", "1e300"], "argument --refine: refine = '1e300' is not an integer"),
    (["--refine", "99999999999"], "refine = 99999999999 is out of range"),
    (["--refine", "2", "--refine-popsize", "4"], r"refine_popsize = 4 is out of range: must be in \[5, 100000\]"),
    (["--refine", "10000", "--refine-popsize", "10000"], "100000000 designs: must be at most 10000000"),
    (["--refine", "1", "FIXED"], "needs a design variable with a range"),
    (["--refine", "1", "POINTS"], "design space is empty: .*--refine searches it"),
])
def test_refine_bad_values_exit_2_one_line(capsys, tmp_path, paper_points, extra, match):
    """Rejected before any case runs: argparse's option check (contract.schema.option_type) or
    core.explore.check_refine."""
    where = {"FIXED": ["--space", _space(tmp_path, "space: {ksf: 2.0e5, ksr: 6.0e5}\n")],
             "POINTS": ["--points", paper_points]}
    args = ["--config", "I"] + [w for a in extra for w in where.get(a, [a])]
    if not set(extra) & set(where):
        args += ["--space", _space(tmp_path, REFINE_SPACE)]
    t0 = time.monotonic()
    try:
        code, out, err = _run(capsys, *args)
    except SystemExit as exc:  # an argparse error exits from parse_args
        code, (out, err) = exc.code, capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(match, err), err
    assert time.monotonic() - t0 < 5.0  # no case ran
