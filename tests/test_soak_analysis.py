"""bench/mission/soak.py's judgement, on made-up samples: growth in RSS or latency is found, a flat run passes."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench" / "mission"))
import soak  # noqa: E402


def rows(rss_growth_mib: float = 0.0, late_wait_ms: float = 5.0, count: int = 60) -> list:
    """Samples every 10 sim s: a process at 100 MiB that grows linearly by ``rss_growth_mib`` over the run, and
    an agent answering in 5 ms a period, ``late_wait_ms`` in the last third."""
    out, wait_sum, periods = [], 0.0, 0
    for i in range(count):
        wait = late_wait_ms if i >= 2 * count // 3 else 5.0
        wait_sum, periods = wait_sum + 1000 * wait, periods + 1000
        out.append(
            {
                "wall_s": 20.0 * i,
                "sim_s": 10.0 * i,
                "rtf": 0.5,
                "answer_wait": {"/a": [wait_sum / periods, periods]},
                "processes": {"/node": [100.0 + rss_growth_mib * i / (count - 1), 0.5 * i]},
                "steal_total_jiffies": [i, 100 * i],
            }
        )
    return out


def test_a_flat_run_passes_with_its_figures():
    figures = soak.analyse(rows(), warm_up=50.0)
    assert figures["problems"] == []
    assert figures["rss"]["/node"]["start_mib"] == figures["rss"]["/node"]["end_mib"] == 100.0
    assert abs(figures["answer_wait"]["/a"]["ratio"] - 1.0) < 1e-9
    assert abs(figures["rss"]["/node"]["cpu_s_per_sim_s_last_third"] - 0.05) < 1e-9
    assert abs(figures["steal_first_third"] - 0.01) < 1e-9


def test_a_growing_process_and_a_slowing_agent_are_reported():
    figures = soak.analyse(rows(rss_growth_mib=40.0, late_wait_ms=8.0), warm_up=50.0)
    assert any(p.startswith("/node: RSS") for p in figures["problems"]), figures["problems"]
    # the last third's mean comes from the counts: 8 ms, not the running mean's 6-ish
    assert abs(figures["answer_wait"]["/a"]["last_third_ms"] - 8.0) < 0.2, figures["answer_wait"]
    assert any(p.startswith("/a: mean answer wait") for p in figures["problems"]), figures["problems"]


def test_a_host_that_slows_down_is_not_read_as_latency_growth():
    """Every process slower by the same factor as a fixed workload (the host, not the mission): no problem; the
    same latency rise on a host of unchanged speed is one."""
    slowed = rows(late_wait_ms=8.0)
    for i, row in enumerate(slowed):
        row["host_probe_s"] = 0.002 if i >= 2 * len(slowed) // 3 else 0.001
    figures = soak.analyse(slowed, warm_up=50.0)
    assert figures["problems"] == [] and abs(figures["host_slowdown_last_third"] - 2.0) < 1e-9, figures
    assert abs(figures["answer_wait"]["/a"]["ratio_per_host_speed"] - 0.8) < 0.05, figures["answer_wait"]
    for row in slowed:
        row["host_probe_s"] = 0.001
    assert any(p.startswith("/a: mean answer wait") for p in soak.analyse(slowed, warm_up=50.0)["problems"])
