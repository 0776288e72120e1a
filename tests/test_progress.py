"""brave_sim.progress: plain lines off a terminal (no carriage returns), quiet means nothing,
None means silent library code; and every long command has --quiet and an example in --help."""
import io

import pytest

from brave_sim.cli import build_parser
from brave_sim.progress import Progress, tasks_of

LONG_COMMANDS = ("eval", "train", "calibrate", "sweep", "voice-eval")


def plain(interval_s=0.0):
    stream = io.StringIO()
    return Progress("brave test", live=False, stream=stream, interval_s=interval_s), stream


def test_plain_lines_count_units_and_never_return_the_carriage():
    progress, stream = plain()
    with progress:
        with progress.task(3, "folds") as task:
            for k in range(3):
                task.advance(description=f"fold {k + 1}/3")
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert all(line.startswith("[brave test] ") for line in lines)
    assert "0/3" in lines[0] and "elapsed" in lines[0]
    assert any("1/3" in line and "left" in line for line in lines)   # a time-left estimate
    assert "3/3" in lines[-1] and "done in" in lines[-1]


def test_plain_lines_are_rate_limited_but_start_and_end_always_show():
    progress, stream = plain(interval_s=3600.0)
    with progress:
        task = progress.task(500, "episodes")
        for _ in range(500):
            task.advance()
        task.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and "0/500" in lines[0] and "500/500" in lines[1]


def test_a_nested_task_shows_beside_its_parent():
    progress, stream = plain()
    with progress:
        with progress.task(2, "fold 1/2 · ensemble") as outer:
            with progress.task(4, "ensemble") as inner:
                inner.advance(description="fitting cnn, stacking fold 1/3")
            outer.advance()
    line = next(line for line in stream.getvalue().splitlines() if "fitting cnn" in line)
    assert "fold 1/2 · ensemble: 0/2" in line and "fitting cnn, stacking fold 1/3: 1/4" in line


def test_quiet_prints_nothing_and_none_is_silent(capsys):
    stream = io.StringIO()
    with Progress("brave test", quiet=True, stream=stream) as progress:
        task = progress.task(2, "units")
        task.advance()
        task.update("more", total=3)
    assert stream.getvalue() == ""
    silent = tasks_of(None)
    with silent.task(5, "library work") as task:
        task.advance()
        task.update("still")
    assert capsys.readouterr() == ("", "")


def test_work_stopped_by_an_error_gets_no_done_line():
    progress, stream = plain()
    with pytest.raises(ValueError):
        with progress:
            progress.task(4, "folds").advance()
            raise ValueError("bad input")
    assert "done in" not in stream.getvalue()


@pytest.mark.parametrize("command", LONG_COMMANDS)
def test_every_long_command_has_quiet_and_an_example(command):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    parser = sub.choices[command]
    assert "--quiet" in parser.format_help()
    assert f"brave {command} " in (parser.epilog or "") and "example" in parser.epilog
