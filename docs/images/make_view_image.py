"""Regenerate docs/images/view.png: python docs/images/make_view_image.py (from the repo root).

The README's picture of ``camplace view``: the clinical gait lab of configs/, the real
Plug-in Gait walk ``gait-pig.c3d`` from ../shared/data/c3d, one camera moved by a click
on a mountable band, in headless Chromium, with the helpers of the browser test
(tests/test_view_browser.py).  Needs ``pip install ".[test]"`` and Debian's chromium.
"""

import sys
from pathlib import Path

root = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(root / "tests"))

from test_view_browser import (  # noqa: E402
    GAIT_LAB,
    GAIT_TRIAL,
    browser_page,
    chromium_path,
    click_lab_point,
    load,
    served,
    target_on_band,
    wait_status,
)

from camplace.app.session import open_session  # noqa: E402
from camplace.commands.view import run_view  # noqa: E402

session = open_session(run_view((), [str(GAIT_TRIAL)], lab=str(GAIT_LAB)))
with served(session) as url, browser_page(chromium_path(), width=1600, height=900) as page:
    load(page, url)
    name, point = target_on_band(session)
    if session.selected != name:
        page.locator(f"#camera label:has-text('{name}')").first.click()
        wait_status(page, f"selected {name}")
    click_lab_point(page, point)
    wait_status(page, f"moved {name}")
    page.mouse.move(5, 880)  # no hover label over the scene
    page.wait_for_timeout(3000)
    page.screenshot(path=str(Path(__file__).with_name("view.png")))
print("wrote", Path(__file__).with_name("view.png"))
