"""Every relative link in the project's markdown files points at a file or folder that git tracks
(a report that only exists in one working tree is a broken link for everyone else: the shipped RL
report under docs/rl-benchmark/ was once hidden by an ignore rule meant for the command's output)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout")
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_every_relative_markdown_link_points_at_a_tracked_path():
    tracked = set(_tracked())
    folders = {str(Path(t).parent) for t in tracked}
    folders |= {str(p) for t in tracked for p in Path(t).parents}
    broken = []
    for md in sorted(t for t in tracked if t.endswith(".md")):
        for m in LINK.finditer((ROOT / md).read_text(encoding="utf-8")):
            link = m.group(1)
            if re.match(r"^[a-z]+:", link):  # http:, https:, mailto:
                continue
            path = os.path.normpath(os.path.join(os.path.dirname(md), link))
            if path not in tracked and path not in folders:
                broken.append(f"{md}: {link}")
    assert not broken, "links to paths git does not track:\n" + "\n".join(broken)
