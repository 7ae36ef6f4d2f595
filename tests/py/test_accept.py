"""Acceptance thresholds: parsing, clear errors, and PASS/FAIL with the failing terms named."""

from __future__ import annotations

import pytest

import result_synth as rs
from dotcal.calibration.accept import (
    METRICS,
    AcceptError,
    Threshold,
    evaluate,
    format_accept,
    parse_accept,
)


@pytest.fixture(scope="module")
def result():
    return rs.make_result(n_views=4, noisy_view=1)


def test_parse_terms_and_round_trip() -> None:
    got = parse_accept(" rms<0.1, fx_std <= 0.5,views>=12,physical_error_max_mm>-1e-3 ")
    assert got == [
        Threshold("rms", "<", 0.1),
        Threshold("fx_std", "<=", 0.5),
        Threshold("views", ">=", 12.0),
        Threshold("physical_error_max_mm", ">", -0.001),
    ]
    assert parse_accept(format_accept(got)) == got
    assert parse_accept("") == [] and parse_accept("   ") == []


@pytest.mark.parametrize(
    ("text", "names"),
    [
        (
            "rms<0.1,fxstd<0.5",
            ["'fxstd'", "Known metrics", "rms [px]", "physical_error_mean_mm [mm]"],
        ),
        ("rms=0.1", ["'rms=0.1'", "METRIC<NUMBER"]),
        ("rms<abc", ["'rms<abc'", "'abc' is not a number"]),
        ("rms<0.1,,views>3", ["empty term"]),
        ("rms<inf", ["finite"]),
    ],
)
def test_errors_name_the_bad_part(text, names) -> None:
    with pytest.raises(AcceptError) as info:
        parse_accept(text)
    for name in names:
        assert name in str(info.value)


def test_every_metric_has_a_unit_and_reads_the_result(result) -> None:
    for metric in METRICS.values():
        assert metric.unit and metric.meaning
    from dotcal.calibration.accept import metric_value

    assert metric_value(result, "rms") == result["rms_px"]
    assert metric_value(result, "fx_std") == result["std"]["fx"]
    assert metric_value(result, "physical_error_max_mm") == result["physical_error_mm"]["max"]
    assert metric_value(result, "worst_view_rms") == max(v["rms_px"] for v in result["views"])
    assert metric_value(result, "views") == 4
    assert metric_value(result, "dots") == 4 * 63
    assert metric_value(result, "skew_std") is None  # held fixed: null in the result


def test_evaluate_pass_and_fail_naming_terms(result) -> None:
    rms = result["rms_px"]
    ok = evaluate(parse_accept(f"rms<{rms * 1.01},fx_std<0.5,views>=4"), result)
    assert ok.passed and ok.label == "PASS" and ok.failures == []
    bad = evaluate(
        parse_accept(f"rms<{rms * 0.99},fx_std<0.5,worst_view_rms<0.2,views>=10"),
        result,
    )
    assert not bad.passed and bad.label == "FAIL"
    failing = [f.split(":")[0] for f in bad.failures]
    assert failing == [f"rms<{rms * 0.99:g}", "worst_view_rms<0.2", "views>=10"]
    assert "measured 4 count" in bad.failures[2]
    assert bad.values["fx_std"] == result["std"]["fx"]


def test_a_metric_the_result_lacks_fails(result) -> None:
    v = evaluate(parse_accept("skew_std<1"), result)
    assert not v.passed and "not available" in v.failures[0]


def test_an_unused_view_is_not_counted(result) -> None:
    r = dict(result)
    r["views"] = [
        *result["views"],
        {"file": "blurred.png", "used": False, "rms_px": None},
    ]
    assert evaluate(parse_accept("views<=4"), r).passed
