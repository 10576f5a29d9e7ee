"""The host's stolen CPU time ``blucy bench`` reports beside its figures (``/proc/stat``)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from blucy.bench_floors import cpu_times, steal_fraction

STAT = """cpu  275704 0 24597 37120 459 0 278 41058 0 0
cpu0 137938 0 12146 19233 168 0 38 20126 0 0
cpu1 137766 0 12451 17887 291 0 240 20932 0 0
intr 1 2 3
"""


def test_the_all_cpus_line_gives_steal_and_the_first_eight_fields():
    assert cpu_times(STAT) == (41058, 275704 + 24597 + 37120 + 459 + 278 + 41058)


def test_a_text_without_the_line_or_the_steal_field_gives_none():
    assert cpu_times("") is None
    assert cpu_times("intr 1 2 3\nctxt 5\n") is None
    assert cpu_times("cpu  1 2 3 4 5 6 7\n") is None  # a kernel without the steal field
    assert cpu_times("cpu  1 2 x 4 5 6 7 8\n") is None
    assert cpu_times("cpu0 1 2 3 4 5 6 7 8\n") is None  # one CPU's line is not the total


def test_steal_between_two_readings():
    assert steal_fraction((100, 1000), (150, 1500)) == 0.1
    assert steal_fraction((100, 1000), (100, 1200)) == 0.0
    assert steal_fraction(None, (1, 2)) is None
    assert steal_fraction((1, 2), None) is None
    assert steal_fraction((5, 10), (5, 10)) is None  # no time passed
    assert steal_fraction((5, 10), (4, 20)) is None  # a counter that went back


@given(
    st.lists(st.integers(0, 2**40), min_size=8, max_size=8),
    st.lists(st.integers(0, 2**30), min_size=8, max_size=8),
)
def test_the_fraction_is_the_stolen_share_of_the_time_that_passed(start, spent):
    line = lambda ticks: "cpu  " + " ".join(map(str, ticks)) + " 0 0\n"  # noqa: E731
    before = cpu_times(line(start))
    after = cpu_times(line([a + b for a, b in zip(start, spent, strict=True)]))
    f = steal_fraction(before, after)
    if sum(spent) == 0:
        assert f is None
    else:
        assert f is not None and 0.0 <= f <= 1.0
        assert f == spent[7] / sum(spent)
