"""`dlac bench --quick --json`: the structure of the result (never its times)."""
from __future__ import annotations

import json

from explorer.cli import main
from kernels import available_backends, backend_problem


def test_bench_quick_json(capsys):
    assert main(["bench", "--quick", "--json", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert {b["name"] for b in res["backends"]} == set(available_backends())
    broken = {n for n in available_backends() if backend_problem(n) is not None}
    for b in res["backends"]:                # a device that builds no program: an entry with the reason
        if b["name"] in broken:
            assert "builds no program here" in b["error"] and "device" not in b
        else:
            assert b["float_type"] == "float64" and b["device"] and b["compile_s"] >= 0
    names = set(available_backends()) - broken
    for key, metric in (("throughput", "seg_per_s"), ("s_solve", "us_per_problem"), ("s_family", "us_per_problem"),
                        ("c_solve", "us_per_curve")):
        rows = res[key]
        assert {r["backend"] for r in rows} == names
        for r in rows:
            assert ("skipped" in r) != (metric in r)
            if metric in r:
                assert len(r["times_s"]) >= 5 and r[metric] > 0 and r["ratio_vs_numpy"] > 0
    numpy_rows = [r for r in res["throughput"] if r["backend"] == "numpy" and "seg_per_s" in r]
    assert all(abs(r["ratio_vs_numpy"] - 1.0) < 1e-12 for r in numpy_rows)
    for r in res["throughput"]:
        assert r["segments"] == r["points"] * (r["N"] + 1)
    s_rows = [r for r in res["s_solve"] if "roots" in r]
    assert {r["mix"] for r in s_rows} == {"alpha<1", "alpha>1"}
    f_rows = [r for r in res["s_family"] if "roots" in r]
    for mix in ("alpha<1", "alpha>1"):          # same answers on every backend, and from the problems as from the candidates
        assert len({(r["roots"], r["chosen"]) for r in s_rows + f_rows if r["mix"] == mix}) == 1
    assert res["peer"] and res["peer"][0]["us_per_fit"] > 0
    e2e = res["end_to_end"]                    # the `dlac sweep` path beside the kernels alone
    assert {(r["backend"], r["shape"]) for r in e2e} == {(n, s) for n in names for s in "SC"}
    timed = [r for r in e2e if "per_problem_us" in r]
    # each row timed or skipped by the budget (a loaded machine's estimate may exceed it); some timed
    assert timed and all(("per_problem_us" in r) != r.get("skipped", "").startswith(("skipped: about", "skipped: measured"))
                     for r in e2e)
    for r in timed:
        assert r["per_problem_us"] > 0 and r["kernel_only_us"] > 0 and 0 <= r["scene_share"] < 1
        assert abs(r["ratio"] - r["per_problem_us"] / r["kernel_only_us"]) <= 1e-9 * r["ratio"]
        assert r["rows"] >= r["chosen"] > 0 and r["problems"] == 100
    for shape in "SC":                         # the same families on every backend
        assert len({(r["rows"], r["chosen"]) for r in timed if r["shape"] == shape}) == 1
    assert {(r["backend"], r["search"]) for r in res["spline"]} == {(n, s) for n in names for s in ("auto", "direct", "grid", "fast")}
    for r in res["spline"]:
        assert ("skipped" in r) != ("ms_per_spline" in r) and r["spans"] == 10 and r["M"] == 64
    viewer = res["viewer"]                     # a drag frame offscreen: auto and every backend
    assert {r["backend"] for r in viewer} == names | {"auto"}
    for r in viewer:
        assert r["N"] == 39 and 0 < r["median_ms"] <= r["max_ms"] and r["used"] in names
        assert r["solve_median_ms"] > 0 and r["draw_median_ms"] > 0
    maps = res["design_map"]                   # a changed alpha to the new design map, every backend
    assert {r["backend"] for r in maps} == names
    for r in maps:
        assert r["problems"] == r["resolution"] ** 2 == (8 ** 2 if r["backend"] == "numpy" else 16 ** 2)
        assert 0 < r["solve_median_ms"] < r["median_ms"] and r["draw_median_ms"] > 0 and r["device"]
    held = res["held"]                         # alpha held on: frames that wait for the map, and by hand
    assert [r["live"] for r in held] in ([False, True], [False, False])    # by hand wherever live_map takes it
    for r in held:
        assert r["frames"] > 0 and 0 < r["frame_median_ms"] <= r["frame_max_ms"] and r["last_ms"] > 0
        assert r["maps"] + r["previews"] >= 1 and r["map_backend"] and r["curve_backend"]
        assert r["previews"] == 0 or r["live"]                              # previews only by hand
    for r in res["c_solve"]:                   # the peer timed beside each timed C row
        if "us_per_curve" in r:
            assert r["peer_us_per_fit"] > 0
            assert abs(r["vs_peer"] - r["peer_us_per_fit"] / r["us_per_curve"]) <= 1e-9 * r["vs_peer"]


def test_bench_workloads_subset(capsys):
    """--workloads: only the sections named; an unknown one is one line and exit 2."""
    assert main(["bench", "--quick", "--json", "--quiet", "--backends", "numpy", "--workloads", "s_family"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["s_family"] and not res["throughput"] and not res["s_solve"] and not res["c_solve"]
    assert main(["bench", "--quick", "--workloads", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dlac: error: unknown workload nope") and err.count("\n") == 1


def test_bench_bad_backend_is_one_line(capsys):
    assert main(["bench", "--quick", "--backends", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dlac: error: unknown backend nope") and err.count("\n") == 1


def test_bench_float32_keeps_the_numpy_reference(capsys):
    """--float32: the device backends in float32, numpy still in float64 as every ratio's basis."""
    others = [b for b in available_backends() if b != "numpy"][:1]
    assert main(["bench", "--quick", "--json", "--quiet", "--float32", "--workloads", "throughput",
                 "--backends", ",".join(["numpy"] + others)]) == 0
    res = json.loads(capsys.readouterr().out)
    kinds = {(b["name"], b["float_type"]) for b in res["backends"]}
    assert ("numpy", "float64") in kinds and ("numpy", "float32") not in kinds
    assert all(ft == "float32" for name, ft in kinds if name != "numpy")
    timed = [r for r in res["throughput"] if "seg_per_s" in r]
    assert any(r["backend"] == "numpy" for r in timed)
    assert all(r["ratio_vs_numpy"] > 0 for r in timed)
