"""The screenshot of the example report (docs/report.md shows it): the top of docs/report_example.html as
headless Chromium draws it, 1280 x 2000 pixels.

    python docs/figures/report_screenshot.py [REPORT.html [SHOT.png]]

Chromium is Debian's (``apt-get install -y chromium``: /usr/bin/chromium), run without a sandbox, a GPU or
any network service, with a profile of its own that is removed afterwards; the page needs none of them
(the report is one self-contained file).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REPORT = ROOT / "docs" / "report_example.html"
OUTPUT = ROOT / "docs" / "report_example.png"
WINDOW = (1280, 2000)
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def screenshot(report: Path = REPORT, output: Path = OUTPUT) -> Path:
    """Draw ``report`` with headless Chromium and save the top WINDOW of it as ``output`` (PNG).

    Parameters
    ----------
    report : pathlib.Path
        The HTML file.
    output : pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``output``.

    Raises
    ------
    FileNotFoundError
        No Chromium on the PATH, or no report.
    subprocess.CalledProcessError
        Chromium failed.
    """
    browser = next((b for b in map(shutil.which, BROWSERS) if b), None)
    if browser is None:
        raise FileNotFoundError(f"none of {', '.join(BROWSERS)} on the PATH: apt-get install -y chromium")
    report, output = Path(report).resolve(), Path(output).resolve()
    if not report.is_file():
        raise FileNotFoundError(f"{report}: no such report (mwa report RESULT.nc -o {report})")
    with tempfile.TemporaryDirectory(prefix="chromium_profile_") as profile:
        subprocess.run(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                f"--user-data-dir={profile}",
                f"--window-size={WINDOW[0]},{WINDOW[1]}",
                f"--screenshot={output}",
                report.as_uri(),
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )
    return output


if __name__ == "__main__":
    args = sys.argv[1:]
    print(screenshot(*(Path(a) for a in args[:2])))
