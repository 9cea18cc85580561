"""The images of the README and docs/ are current: every one is drawn by docs/make_images.py,
the quick ones drawn again here look the same, and the sweep figures were drawn from the
decks' present statements (issue 26)."""

from __future__ import annotations

import json
import re
import sys

import pytest

from doccheck import DOCUMENTS, ROOT

sys.path.insert(0, str(ROOT / "docs"))
import make_images  # noqa: E402

RECORD = json.loads(make_images.RECORD.read_text())
QUICK = ("polynomial_XD1.png", "polynomial_graph.png")


def test_every_image_the_docs_show_is_in_docs_img_and_recorded_by_the_script():
    shown = set()
    for document in DOCUMENTS:
        shown |= {m.split("/")[-1] for m in re.findall(r"\]\(((?:docs/)?img/[^)]+\.png)\)", document.read_text())}
    on_disk = {p.name for p in make_images.IMAGES.glob("*.png")}
    assert shown <= on_disk, f"shown but not in docs/img: {shown - on_disk}"
    assert on_disk <= set(RECORD), f"in docs/img but not drawn by docs/make_images.py: {on_disk - set(RECORD)}"


def test_every_image_was_drawn_from_its_decks_present_statements():
    stale = {name: entry["deck"] for name, entry in RECORD.items()
             if "deck" in entry and make_images.deck_digest(ROOT / entry["deck"]) != entry["deck_sha256"]}
    assert not stale, f"drawn from another version of the deck (run docs/make_images.py): {stale}"


@pytest.fixture(scope="module")
def redrawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("img")
    make_images.quick_images(out)
    return out


@pytest.mark.parametrize("name", QUICK)
def test_a_quick_image_drawn_again_looks_the_same(redrawn, name):
    from matplotlib.testing.compare import compare_images

    difference = compare_images(str(make_images.IMAGES / name), str(redrawn / name), tol=2.0)
    assert difference is None, f"docs/img/{name} is not what the program draws now (run docs/make_images.py): {difference}"
