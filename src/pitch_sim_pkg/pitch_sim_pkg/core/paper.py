"""The paper's printed values (Cao, Rakheja & Su 2008, Tables 1–6) as data, and its misprints.

Values are kept as the printed strings so that the number of printed decimals (the rounding a
recomputed value must match) is part of the data: "0.906" means "rounds to 0.906",
"1" means "rounds to 1".
"""

from __future__ import annotations

from decimal import Decimal

#: Tables 1–3: config → tuning → (ksf kN/m, ksr kN/m, β rad, PM, PSR, CPSR), as printed.
TABLES_1_3: dict[str, dict[str, tuple[str, str, str, str, str, str]]] = {
    "I": {
        "S1": ("312.3", "587.7", "0.63", "0", "0.906", "0.906"),
        "S2": ("222.3", "677.7", "0.52", "0.1", "0.744", "0.784"),
        "S3": ("132.3", "767.7", "0.39", "0.2", "0.502", "0.661"),
        "S4": ("402.3", "497.7", "0.73", "-0.1", "0.989", "1.029"),
        "S5": ("492.3", "407.7", "0.83", "-0.2", "0.991", "1.151"),
    },
    "II": {
        "S1": ("312.3", "312.3", "0.79", "0", "1", "1"),
        "S2": ("222.3", "402.3", "0.64", "0.144", "0.917", "1"),
        "S3": ("132.3", "492.3", "0.48", "0.288", "0.668", "1"),
        "S4": ("402.3", "222.3", "0.93", "-0.144", "0.917", "1"),
        "S5": ("492.3", "132.3", "1.09", "-0.288", "0.668", "1"),
    },
    "III": {
        "S1": ("374.76", "249.84", "0.89", "0", "0.96", "0.96"),
        "S2": ("312.3", "312.3", "0.79", "0.1", "1", "1.04"),
        "S3": ("249.84", "374.76", "0.67", "0.2", "0.96", "1.12"),
        "S4": ("437.22", "187.38", "0.99", "-0.1", "0.84", "0.88"),
        "S5": ("499.68", "124.92", "1.11", "-0.2", "0.64", "0.8"),
    },
}
TABLE_1_3_COLUMNS: tuple[str, ...] = ("ksf", "ksr", "beta", "pm", "psr", "cpsr")

#: The two known misprints of Tables 1–3 (MODEL.md): (config, tuning, column) → what the
#: correct value computes to. Table 1 S3 CPSR = 0.502 + 4·0.2² = 0.6616 (printed 0.661);
#: Table 3 S3 β = atan(√(249.84/374.76)) = 0.685 (printed 0.67).
MISPRINTS: dict[tuple[str, str, str], str] = {
    ("I", "S3", "cpsr"): "printed 0.661; PSR + 4·PM² = 0.6616 rounds to 0.662",
    ("III", "S3", "beta"): "printed 0.67; atan(sqrt(ksf/ksr)) = 0.685",
}

#: Table 4: config → tuning → (vertical NCA, pitch NCA), as printed.
TABLE_4: dict[str, dict[str, tuple[str, str]]] = {
    "I": {"S1": ("1", "1"), "S2": ("1.016", "0.794"), "S3": ("0.983", "0.735"),
          "S4": ("0.989", "1.142"), "S5": ("1.048", "1.156")},
    "II": {"S1": ("1", "1"), "S2": ("1.072", "0.846"), "S3": ("1.027", "0.853"),
           "S4": ("0.901", "1.05"), "S5": ("1.061", "0.993")},
    "III": {"S1": ("1", "1"), "S2": ("1.079", "0.906"), "S3": ("1.053", "0.891"),
            "S4": ("0.849", "1.03"), "S5": ("1.024", "0.967")},
}
#: Table 5: config → tuning → NCD, as printed.
TABLE_5: dict[str, dict[str, str]] = {
    "I": {"S1": "1", "S2": "0.972", "S3": "0.992", "S4": "1.03", "S5": "1.062"},
    "II": {"S1": "1", "S2": "0.995", "S3": "1.056", "S4": "1.016", "S5": "1.064"},
    "III": {"S1": "1", "S2": "0.982", "S3": "0.98", "S4": "1.032", "S5": "1.086"},
}
#: Table 6: config → tuning → NCST, as printed.
TABLE_6: dict[str, dict[str, str]] = {
    "I": {"S1": "1", "S2": "1.022", "S3": "1.019", "S4": "0.972", "S5": "0.949"},
    "II": {"S1": "1", "S2": "1.007", "S3": "1.006", "S4": "0.997", "S5": "0.996"},
    "III": {"S1": "1", "S2": "0.998", "S3": "0.997", "S4": "1.013", "S5": "1.027"},
}


def decimals(printed: str) -> int:
    """Number of decimals of a printed value ("0.906" → 3, "1" → 0)."""
    exp = Decimal(printed).as_tuple().exponent
    return max(0, -int(exp))


def _finest_decimals() -> int:
    """The most decimals any value of Tables 1–6 is printed with (3)."""
    strings = [v for cfg in TABLES_1_3.values() for row in cfg.values() for v in row[2:]]
    strings += [v for cfg in TABLE_4.values() for row in cfg.values() for v in row]
    strings += [v for table in (TABLE_5, TABLE_6) for cfg in table.values() for v in cfg.values()]
    return max(decimals(v) for v in strings)


#: The precision a whole number of the tables is checked at: the paper drops trailing zeros
#: ("1" beside "0.906" is 1.000: S1's normalized 1, PM = 0 by design), so a printed "1" is
#: not "anything from 0.5 to 1.5".
WHOLE_NUMBER_DECIMALS: int = _finest_decimals()


def matches_printed(value: float, printed: str) -> bool:
    """True if ``value`` rounds to ``printed`` at its printed precision (half-up, with 1e-9 slack
    so an exact tie such as 0.9605 → "0.96" is not decided by floating-point noise). A whole
    number ("0", "1") is checked at WHOLE_NUMBER_DECIMALS (±0.0005), not at ±0.5."""
    places = decimals(printed) or WHOLE_NUMBER_DECIMALS
    half = 0.5 * 10.0 ** (-places)
    return abs(value - float(printed)) <= half + 1e-9


def table_1_3_value(config: str, tuning: str, column: str) -> str:
    """The printed string of ``column`` (one of TABLE_1_3_COLUMNS) for a paper case."""
    return TABLES_1_3[config][tuning][TABLE_1_3_COLUMNS.index(column)]
