"""Tables 1–3 of the paper reproduced from the spring rates, to the printed rounding."""

import pytest

from pitch_sim_pkg.core import paper
from pitch_sim_pkg.core.measures import suspension_measures
from pitch_sim_pkg.core.params import CONFIG_NAMES, TUNING_NAMES, TUNINGS, vehicle

CASES = [(c, t) for c in CONFIG_NAMES for t in TUNING_NAMES]


@pytest.mark.parametrize("config,tuning", CASES)
def test_tables_1_3_reproduced_except_known_misprints(config, tuning):
    s = suspension_measures(vehicle(config, tuning))
    for col in ("beta", "pm", "psr", "cpsr"):
        printed = paper.table_1_3_value(config, tuning, col)
        ok = paper.matches_printed(s[col], printed)
        assert ok != ((config, tuning, col) in paper.MISPRINTS), (config, tuning, col, s[col], printed)


@pytest.mark.parametrize("config,tuning", CASES)
def test_printed_spring_rates_are_the_parameters(config, tuning):
    ksf, ksr = (float(v) * 1e3 for v in paper.TABLES_1_3[config][tuning][:2])
    assert TUNINGS[config][tuning] == pytest.approx((ksf, ksr))


def test_misprints_are_exactly_the_two_model_md_names():
    assert set(paper.MISPRINTS) == {("I", "S3", "cpsr"), ("III", "S3", "beta")}
    s = suspension_measures(vehicle("I", "S3"))
    assert round(s["cpsr"], 4) == 0.6616
    assert round(suspension_measures(vehicle("III", "S3"))["beta"], 3) == 0.685


def test_rounding_helper():
    assert paper.decimals("0.906") == 3 and paper.decimals("1") == 0 and paper.decimals("-0.1") == 1
    assert paper.matches_printed(0.9064, "0.906") and not paper.matches_printed(0.9066, "0.906")
    assert paper.matches_printed(0.96049, "0.96") and not paper.matches_printed(0.9549, "0.96")
    # a whole number is the value with its trailing zeros dropped, at the tables' finest precision
    assert paper.WHOLE_NUMBER_DECIMALS == 3
    assert paper.matches_printed(1.0004, "1") and paper.matches_printed(-0.0004, "0")
    for off in (0.0006, 0.01, 0.4, 0.5):
        assert not paper.matches_printed(1.0 + off, "1") and not paper.matches_printed(1.0 - off, "1")
        assert not paper.matches_printed(off, "0") and not paper.matches_printed(-off, "0")


def test_tables_4_6_cover_every_case_and_s1_is_one():
    for table in (paper.TABLE_5, paper.TABLE_6):
        assert set(table) == set(CONFIG_NAMES)
        for c in CONFIG_NAMES:
            assert set(table[c]) == set(TUNING_NAMES) and table[c]["S1"] == "1"
    for c in CONFIG_NAMES:
        assert paper.TABLE_4[c]["S1"] == ("1", "1")
