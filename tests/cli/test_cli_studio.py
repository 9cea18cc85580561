"""``mimic studio``: serves a folder (or a deck and its folder) on 127.0.0.1, prints the address."""

import json
import os
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest
from interrupt import ctrl_c_default

ROOT = Path(__file__).resolve().parents[2]
POLYNOMIAL = ROOT / "decks" / "polynomial.deck"


def mimic(*args):
    return subprocess.run([sys.executable, "-m", "mimic", *map(str, args)], capture_output=True, text=True, timeout=60)


def test_the_studio_serves_a_deck_and_its_folder_until_ctrl_c(tmp_path):
    deck = tmp_path / "lesson.deck"
    deck.write_text(POLYNOMIAL.read_text())
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    process = subprocess.Popen([sys.executable, "-m", "mimic", "studio", str(deck), "--port", "0", "--no-browser"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                               preexec_fn=ctrl_c_default)
    try:
        line = process.stdout.readline()
        found = re.search(r"at (http://127\.0\.0\.1:(\d+)/\?token=(\S+))", line)
        assert found and str(tmp_path) in line, line
        port, token = found.group(2), found.group(3)
        request = urllib.request.Request(f"http://127.0.0.1:{port}/api/info", headers={"X-Mimic-Token": token})
        with urllib.request.urlopen(request, timeout=30) as reply:
            info = json.loads(reply.read())
        assert info["initial"] == "lesson.deck" and info["decks"] == ["lesson.deck"] and info["folder"] == str(tmp_path)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30) as reply:
            assert b"mimic studio" in reply.read()
    finally:
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    assert process.returncode == 0 and "stopped" in err and "Traceback" not in err


@pytest.mark.parametrize("args, words", [
    (["nowhere.deck"], "no such deck or folder: nowhere.deck"),
    ([ROOT / "pyproject.toml"], "is not a deck"),
    ([".", "--port", "70000"], "--port must be 0 to 65535"),
    ([".", "--timeout", "0"], "--timeout must be positive"),
])
def test_a_bad_argument_is_one_line_and_exit_2(args, words):
    result = mimic("studio", *args, "--no-browser")
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr


def test_a_port_in_use_is_named(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = mimic("studio", tmp_path, "--port", port, "--no-browser")
    assert result.returncode == 2 and f"port {port}" in result.stderr
