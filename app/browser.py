"""How to launch Debian's headless Chromium here (see ../shared/VISER.md): for the browser tests
and ``python -m app.measure``."""

CHROMIUM = "/usr/bin/chromium"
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
