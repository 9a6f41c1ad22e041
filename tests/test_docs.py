"""The documentation: the README stays a user's page, the site builds with ``--strict``, and the
scene file reference in the built site says what the code's rules say."""

from __future__ import annotations

import html
import importlib.util
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import pytest

from wbmc.attractors import Attractor, attractor_classes, registered

REPO = Path(__file__).resolve().parent.parent
TEST_COMMAND = (
    'python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && .venv/bin/python -m pytest'
)
# "issue 24", "Issues 2 and 3", "#24": internal issue numbers (not colours like "#999",
# #1f77b4 or color: #000;, not HTML entities like &#9632;)
ISSUE_REF = re.compile(
    r"\bissues?\s+#?\d+|(?:^|(?<=[\s(\[,]))#\d{1,5}(?![\w\"';])", re.IGNORECASE | re.MULTILINE
)


def _scanned_files() -> list[Path]:
    files = [REPO / "README.md", REPO / "mkdocs.yml"]
    for folder, patterns in (
        ("docs", ("*.md", "*.py")),
        ("wbmc", ("*.py", "*.md", "*.toml", "*.hpp", "*.cpp")),
        ("app", ("*.py", "*.md", "*.toml", "*.js", "*.html")),
    ):
        for pattern in patterns:
            files += sorted((REPO / folder).rglob(pattern))
    return [f for f in files if "__pycache__" not in f.parts]


def test_readme_is_a_short_page() -> None:
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines; at most 200"


def test_readme_keeps_the_test_command_that_ci_runs() -> None:
    readme = (REPO / "README.md").read_text().splitlines()
    assert TEST_COMMAND in readme  # the line itself, byte for byte
    assert TEST_COMMAND in (REPO / ".ci" / "run").read_text().splitlines()


def test_no_internal_issue_numbers() -> None:
    found = []
    for path in _scanned_files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if ISSUE_REF.search(line):
                found.append(f"{path.relative_to(REPO)}:{number}: {line.strip()}")
    assert not found, "internal issue numbers (name the feature instead):\n" + "\n".join(found)


def test_the_issue_pattern_catches_what_it_should() -> None:
    for text in ("see issue 24", "Issues 2 and 3", "(#24)", "fixed in #7.", "issue #12", "#3 done"):
        assert ISSUE_REF.search(text), text
    for text in ('"#1f77b4"', '"#000000"', 'stroke="#999"', "color: #999;", "&#9632;", "# 1. go"):
        assert not ISSUE_REF.search(text), text


def test_readme_links_to_files_that_exist() -> None:
    text = (REPO / "README.md").read_text()
    targets = re.findall(r"\]\(((?!https?:|#|<)[^)\s]+)\)", text)
    assert targets
    missing = [t for t in targets if not (REPO / t.split("#")[0]).exists()]
    assert not missing, missing


def _hook():
    """The mkdocs hook module, loaded from its file."""
    path = REPO / "docs" / "hooks" / "scene_reference.py"
    spec = importlib.util.spec_from_file_location("scene_reference_hook", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The site built by ``mkdocs build --strict`` (any warning fails the build)."""
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(REPO / "mkdocs.yml"),
         "-d", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},  # Material's notice, not a warning
    )  # fmt: skip
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


def test_mkdocs_build_strict_passes(site: Path) -> None:
    for page in ("index.html", "playground/index.html", "scene-reference/index.html"):
        assert (site / page).is_file(), page
    assert (site / "assets" / "screenshots" / "playground.png").is_file()  # the README's picture


def _text(cell: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", cell)).strip()


def _rows(section: str) -> dict[str, list[str]]:
    """A section's table rows by their first cell's text."""
    rows = {}
    for row in re.findall(r"<tr>(.*?)</tr>", section, flags=re.S):
        cells = [_text(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row, flags=re.S)]
        if cells:
            rows[cells[0]] = cells
    return rows


def _attractor_sections(page: str) -> dict[str, str]:
    """The built page's attractor sections, by their table header (``[attractors.mom_j]``)."""
    parts = re.split(r"<h3[^>]*>", page)
    sections = {}
    for part in parts[1:]:
        title = _text(part.split("</h3>", 1)[0])
        match = re.match(r"(\[(?:attractors\.\w+|end_effectors\.<site>)\])", title)
        if match:
            sections[match.group(1)] = part
    return sections


def test_the_built_reference_has_every_parameter_with_its_rule(site: Path) -> None:
    page = (site / "scene-reference" / "index.html").read_text()
    sections = _attractor_sections(page)
    for cls in attractor_classes():
        header = "[end_effectors.<site>]" if cls.per_site else f"[attractors.{cls.kind}]"
        assert header in sections, f"no section for {header}"
        rows = _rows(sections[header])
        for p in cls.params():
            assert p.name in rows, f"{header}: no row for {p.name}"
            allowed = rows[p.name][1]
            if p.kind in ("number", "joint_map", "vector"):
                assert p.interval().split(" ")[0] in allowed or p.kind == "vector", (p, allowed)
            if p.kind == "number":
                assert allowed == p.interval(), f"{header} {p.name}: {allowed!r}"
            if p.kind == "choice":
                assert all(f'"{c}"' in allowed for c in p.choices), (p, allowed)
            assert rows[p.name][3] == p.unit, f"{header} {p.name}: unit {rows[p.name][3]!r}"


def test_the_built_reference_has_the_loaders_keys(site: Path) -> None:
    from wbmc.realism import REALISM_RULES
    from wbmc.scene import loader
    from wbmc.scene.events import event_types

    rows = _rows((site / "scene-reference" / "index.html").read_text())
    for key in loader._TOP_KEYS:
        assert key in rows, key
    for key, rule in REALISM_RULES.items():
        assert rows[key][1] == rule.interval(), key
    for kind, cls in event_types().items():
        assert all(k in rows[kind][1] for k in cls.keys), kind


def test_the_reference_follows_the_code() -> None:
    """A range changed in the class's metadata is the range on the page."""
    hook = _hook()

    def probe(hi: float) -> type[Attractor]:
        @dataclass
        class Probe(Attractor):
            """Probe: damps every generalized velocity."""

            kind: ClassVar[str] = "docs_probe"
            label: ClassVar[str] = "Probe: velocity damping"
            gain: float = field(default=1.0, metadata={"lo": 0.0, "hi": hi, "unit": "1/s"})

            def generalized_force(self, state):
                return -self.gain * state.v

        return Probe

    for hi in (10.0, 20.0):
        with registered():  # defining the class registers it; the registry is restored after
            cls = probe(hi)
            text = hook.render()
        section = text.split("### `[attractors.docs_probe]`", 1)[1].split("\n### ", 1)[0]
        row = next(line for line in section.splitlines() if line.startswith("| `gain` |"))
        assert f"`[0, {hi:g}] 1/s`" in row, row
        assert row.split("|")[2].strip() == f"`{cls.params()[2].interval()}`"
    assert "docs_probe" not in hook.render()  # the registry is restored


def test_the_library_pages_examples_run() -> None:
    """The Python blocks of "The library on its own" run as written (from the repository)."""
    text = (REPO / "docs" / "library.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    cwd = os.getcwd()
    try:
        os.chdir(REPO)  # the blocks name scenes/ relative to the repository
        for block in blocks:
            exec(compile(block, "docs/library.md", "exec"), {})
    finally:
        os.chdir(cwd)
