"""How to launch Debian's headless Chromium (``RIGIDINT_CHROMIUM``, default /usr/bin/chromium):
for the browser tests and tests/measure.py."""

import os

CHROMIUM = os.environ.get("RIGIDINT_CHROMIUM", "/usr/bin/chromium")
#: no GPU: WebGL through SwiftShader; no network traffic of its own
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def launch(playwright, user_data_dir: str, flags: list[str] | None = None, **options):
    """Debian's Chromium, headless, in a fresh profile (``launch()`` refuses --user-data-dir)."""
    return playwright.chromium.launch_persistent_context(
        user_data_dir,
        executable_path=CHROMIUM,
        args=flags or FLAGS,
        headless=True,
        viewport={"width": 1400, "height": 900},
        **options,
    )


def launch_browser(playwright, flags: list[str] | None = None):
    """Debian's Chromium, headless, as one browser for several tests (``new_context()`` gives
    each its own fresh storage)."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=flags or FLAGS, headless=True)
