"""Headless Chromium for the playback pages' browser tests (WebGL through SwiftShader)."""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

#: Chromium's flags: headless, software WebGL (Chromium no longer falls back to
#: SwiftShader unasked), no network chatter, an 800×600 window.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
    "--disable-quic",
    "--window-size=800,600",
)
CHROMIUM_TIMEOUT = 90.0  # [s]


def png_pixels(path: Path) -> np.ndarray:
    """An RGB screenshot as an (H, W, 3) int array (Pillow comes with meshcat)."""
    from PIL import Image

    with Image.open(path) as img:
        return np.asarray(img.convert("RGB"), dtype=int)


@pytest.fixture
def screenshot() -> Callable[[Path, Path, int], np.ndarray]:
    """``screenshot(page, shot, virtual_ms)``: open ``page`` in headless Chromium, let
    ``virtual_ms`` of page time pass, save the screenshot as ``shot`` and return its pixels.

    Skips without Chromium, except on CI (``CI`` set), where the browser test must run.
    """
    chromium = shutil.which("chromium")
    if chromium is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (CI must run the browser test)")
        pytest.skip("chromium is not installed")

    def take(page: Path, shot: Path, virtual_ms: int) -> np.ndarray:
        cmd = [
            chromium,
            *CHROMIUM_FLAGS,
            f"--virtual-time-budget={virtual_ms}",
            f"--user-data-dir={shot.with_suffix('.profile')}",
            f"--screenshot={shot}",
            page.resolve().as_uri(),
        ]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=CHROMIUM_TIMEOUT)
        assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
        return png_pixels(shot)

    return take
