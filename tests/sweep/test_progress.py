import io

from mimic.sweep.progress import SweepProgress, render


def test_the_line_shows_runs_done_the_rate_and_the_time_left():
    text = render(3000, 10000, elapsed=6.0)
    assert "3,000/10,000 runs" in text and "500 runs/s" in text and "0:14 left" in text
    assert text.startswith("[" + "#" * 9 + " ")


def test_the_rate_of_a_resumed_sweep_counts_only_the_runs_made_now():
    assert "100 runs/s" in render(6000, 10000, elapsed=10.0, skipped=5000)


def test_before_any_run_the_rate_and_time_left_are_unknown_and_at_the_end_the_time_taken_shows():
    assert "- runs/s  ? left" in render(0, 10, elapsed=0.0)
    assert "1:05:00 taken" in render(10, 10, elapsed=3900.0)


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_off_a_terminal_a_plain_line_is_written_per_tenth_of_the_runs():
    stream, clock = io.StringIO(), Clock()
    bar = SweepProgress(100, stream=stream, clock=clock)
    for done in range(0, 101, 5):
        clock.now += 1
        bar.update(done)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("[" + "#" * 30 + "] 100/100 runs")


def test_quiet_writes_nothing():
    stream = io.StringIO()
    bar = SweepProgress(10, enabled=False, stream=stream)
    bar.update(5)
    bar.update(10)
    bar.close()
    assert stream.getvalue() == ""


def test_the_runs_under_way_move_the_bar_the_rate_and_the_time_left_not_the_count_done():
    text = render(0, 10000, elapsed=10.0, running=500.0)
    assert "0/10,000 runs (+500 under way)" in text and "50 runs/s" in text and "3:10 left" in text
    assert text.startswith("[" + "#" * 2 + " ")
    assert "under way" not in render(10000, 10000, elapsed=10.0, running=0.0)


def test_off_a_terminal_the_runs_under_way_count_toward_the_tenths():
    stream, clock = io.StringIO(), Clock()
    bar = SweepProgress(1000, stream=stream, clock=clock)
    for running in (0.0, 50.0, 120.0, 250.0):  # one chunk of 1000 runs, a quarter done
        clock.now += 2
        bar.update(0, running)
    assert [line.split("]")[1].split("  ")[0] for line in stream.getvalue().splitlines()] == [
        " 0/1,000 runs", " 0/1,000 runs (+120 under way)", " 0/1,000 runs (+250 under way)"]
