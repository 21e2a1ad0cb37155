"""Every relative link in README.md, docs/ and studies/ points at a file that exists, and every
#anchor into a markdown file at one of its headings (GitHub's anchor rule)."""
import glob
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _pages():
    pages = [os.path.join(ROOT, "README.md")]
    for folder in ("docs", "studies"):
        pages += glob.glob(os.path.join(ROOT, folder, "**", "*.md"), recursive=True)
    return sorted(pages)


def anchors(path) -> set:
    """GitHub's heading anchors of a markdown file: lower case, punctuation dropped, spaces -> -."""
    out = set()
    fenced = False
    for line in open(path, encoding="utf-8"):
        if line.startswith("```"):
            fenced = not fenced
        m = re.match(r"#+\s+(.*)", line)
        if m and not fenced:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            out.add(slug)
    return out


def test_the_anchor_rule():
    import tempfile
    with tempfile.NamedTemporaryFile("w", suffix=".md", delete=False) as f:
        f.write("# Recipes: the loss terms (`recipe=`), apart from the sizes\n```\n# not a heading\n```\n")
    assert anchors(f.name) == {"recipes-the-loss-terms-recipe-apart-from-the-sizes"}
    os.unlink(f.name)


@pytest.mark.parametrize("page", _pages(), ids=lambda p: os.path.relpath(p, ROOT))
def test_relative_links_resolve(page):
    bad = []
    for target in LINK.findall(open(page, encoding="utf-8").read()):
        if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        full = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
        if not os.path.exists(full):
            bad.append(f"{target}: no such file")
        elif anchor and full.endswith(".md") and anchor not in anchors(full):
            bad.append(f"{target}: no heading #{anchor}")
    assert not bad, f"{os.path.relpath(page, ROOT)}: " + "; ".join(bad)
