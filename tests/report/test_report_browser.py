"""The report page in a real headless Chromium: it loads without errors and every image is there.

Chromium is driven over the DevTools protocol on a pipe (``chromium.py``, stdlib
only, no network). A negative control shows that the check catches a missing
and a corrupt image.
"""

from __future__ import annotations

import io

import pytest

from .chromium import check_page, chromium_path

pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(chromium_path() is None,
                                 reason="chromium is not installed (Debian: apt-get install chromium; .ci/run does)")]


@pytest.mark.slow
def test_report_page_loads_without_errors_and_every_image_decodes(full_report):
    from PIL import Image

    seen = check_page(full_report.folder / "index.html")
    assert seen.errors == []
    assert seen.title.startswith("pendulum")
    assert ["plant", "qft", "shaper", "loop", "payload", "firmware"] == seen.sections[:6]
    listed = sorted("figures/" + f["name"] for figs in full_report.metrics["figures"].values() for f in figs)
    assert sorted(i["src"] for i in seen.images) == listed
    for img in seen.images:
        assert img["complete"] and img["decoded"], img
        assert img["naturalWidth"] > 0 and img["naturalHeight"] > 0, img
    with Image.open(io.BytesIO(seen.screenshot)) as shot:
        assert shot.format == "PNG" and shot.size[0] > 0
        low, high = shot.convert("L").getextrema()
        assert low < high                                    # something was drawn


def test_the_check_catches_missing_and_corrupt_images(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    (tmp_path / "page.html").write_text('<!doctype html><html><head><meta charset="utf-8"><title>t</title></head>'
                                        '<body><img src="missing.png"><img src="bad.png"></body></html>')
    seen = check_page(tmp_path / "page.html")
    by_src = {i["src"]: i for i in seen.images}
    assert not by_src["missing.png"]["decoded"] and by_src["missing.png"]["naturalWidth"] == 0
    assert not by_src["bad.png"]["decoded"] and by_src["bad.png"]["naturalWidth"] == 0
    assert any("missing.png" in e or "ERR_FILE_NOT_FOUND" in e for e in seen.errors)


def test_the_check_catches_script_errors(tmp_path):
    (tmp_path / "page.html").write_text("<!doctype html><html><head><title>t</title></head><body>"
                                        "<script>console.error('boom'); undefinedFunction();</script></body></html>")
    seen = check_page(tmp_path / "page.html")
    assert any("console.error" in e for e in seen.errors)
    assert any("exception" in e for e in seen.errors)
