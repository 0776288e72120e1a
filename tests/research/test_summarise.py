"""research/decoder/summarise.py as a command: --help is the usage, a run that is not there is
one sentence (exit 2), never a traceback; a real run's table is printed."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RUN = "artifacts_confounded_cv"


def summarise(*args):
    return subprocess.run([sys.executable, "-m", "research.decoder.summarise", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_help_is_the_usage():
    done = summarise("--help")
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert done.stdout.startswith("usage:") and "--paired" in done.stdout and "--epochs" in done.stdout


def test_a_run_that_is_not_there_is_one_sentence():
    done = summarise("no_such_run")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.strip().splitlines()[-1].endswith(
        f"no results.json in {REPO / 'docs' / 'results' / 'no_such_run'}")
    bad = summarise("--paired", RUN, "ensemble")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr


def test_a_run_prints_its_table():
    done = summarise(RUN)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"**{RUN}**") and "| model | accuracy |" in done.stdout
