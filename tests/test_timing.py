"""The bench's stopwatch charges each section its own time (time injected, not measured)."""

from brachia_cli import timing


def test_nested_sections_are_charged_their_own_time(monkeypatch):
    now = iter([0.0, 1.0, 3.0, 10.0])  # outer starts, inner starts, inner ends, outer ends
    monkeypatch.setattr(timing.time, "perf_counter", lambda: next(now))
    watch = timing.Stopwatch()
    with watch.section("resets"), watch.section("read_back"):
        pass
    assert watch.seconds == {"read_back": 2.0, "resets": 8.0}


def test_the_off_switch_reads_no_clock(monkeypatch):
    def no_clock():
        raise AssertionError("OFF read the clock")

    monkeypatch.setattr(timing.time, "perf_counter", no_clock)
    with timing.OFF.section("physics"), timing.OFF.section("read_back"):
        pass
