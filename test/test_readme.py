"""The README and the pages of docs/ stay true.

The README is the front door: short, every page it links there, every link in it and in
docs/*.md resolving (files and #anchors), every `make` target they name in the Makefile, its
summary of the results equal to the report pages' verdicts. The tables moved to docs/ stay
complete: every scenario, every executable, every make target.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

from stanford_arm_sim.scenario import list_scenarios

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [ROOT / "README.md", *DOCS]

# Pages another branch writes (docs/nodes.md: every node's parameters, generated from their
# schemas). Linked already; a link to one is not checked while it is missing, and the test
# below fails as soon as it lands, so that it leaves this set and gets checked like the rest.


def _prose(text: str) -> str:
    """The text outside fenced code blocks, inline code spans replaced by a placeholder."""
    kept, fence = [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fence = not fence
        elif not fence:
            kept.append(re.sub(r"`[^`]*`", "x", line))
    return "\n".join(kept)


def _code_lines(text: str) -> list[str]:
    lines, fence = [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fence = not fence
        elif fence:
            lines.append(line)
    return lines


def _links(text: str) -> list[str]:
    return re.findall(r"\[[^\]]*\]\(([^)\s]+)\)", _prose(text))


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    fence = False
    for line in page.read_text().split("\n"):
        if line.startswith("```"):
            fence = not fence
            continue
        m = None if fence else re.match(r"^#+ (.*)$", line)
        if m:
            a = _anchor(m.group(1))
            n = seen.get(a, 0)
            out.add(a if n == 0 else f"{a}-{n}")
            seen[a] = n + 1
    return out


def _make_targets() -> set[str]:
    return set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M))


def test_readme_starts_with_the_two_commands():
    first_block = README.split("```")[1]
    assert re.findall(r"^make (\w+)", first_block, re.M) == ["demo", "test"]


def test_readme_is_a_front_door():
    assert len(README.split("\n")) < 200
    assert "../shared" not in README, "a clone has no ../shared: cite the dissertation instead"
    assert not re.search(r"\bissues? \d+", README), "the README cites no issue numbers"


def test_every_page_the_readme_links_exists():
    pages = [t for t in _links(README) if not re.match(r"^[a-z]+:", t) and not t.startswith("#")]
    assert {"docs/launching.md", "docs/nodes.md", "docs/bad_input.md", "docs/sweeps.md",
            "docs/performance.md", "docs/developing.md", "CITATION.cff"} <= {t.split("#")[0] for t in pages}
    for target in pages:
        path = ROOT / target.split("#")[0]
        assert path.exists(), f"README links {target}, which does not exist"


def test_every_relative_link_resolves():
    broken = []
    for page in PAGES:
        for target in _links(page.read_text()):
            if re.match(r"^[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            path = (page.parent / file).resolve() if file else page
            name = f"{page.relative_to(ROOT)}: {target}"
            if not path.exists():
                broken.append(f"{name} (no such file)")
            elif anchor and (path.suffix != ".md" or anchor not in _anchors(path)):
                broken.append(f"{name} (no such heading)")
    assert not broken, broken


def test_every_file_the_front_pages_name_exists():
    """Paths in code spans of the README and docs/developing.md (`test/control/...py`)."""
    for page in (ROOT / "README.md", ROOT / "docs" / "developing.md"):
        for path in re.findall(r"`([\w.-]+(?:/[\w.-]+)+\.(?:py|yaml|json|md|cfg|urdf))`", page.read_text()):
            assert (ROOT / path).is_file(), f"{page.relative_to(ROOT)} names {path}"


def test_every_make_target_named_exists():
    targets = _make_targets()
    for page in PAGES:
        text = page.read_text()
        named = re.findall(r"`make ([\w-]+)", text)
        named += [m.group(1) for line in _code_lines(text) if (m := re.match(r"^\s*make ([\w-]+)", line))]
        for target in named:
            assert target in targets, f"{page.relative_to(ROOT)} names `make {target}`, which the Makefile lacks"


def test_the_targets_table_lists_every_target():
    page = (ROOT / "docs" / "developing.md").read_text()
    rows = set(re.findall(r"^\| `make ([\w-]+)` \|", page, re.M))
    assert rows == _make_targets(), "docs/developing.md's table of make targets"


def test_the_launching_page_shows_every_scenario():
    page = (ROOT / "docs" / "launching.md").read_text()
    for name, _ in list_scenarios():
        assert f"| `{name}` |" in page, name


def test_the_docs_name_every_executable():
    text = README + "".join((ROOT / "docs" / p).read_text()
                            for p in ("launching.md", "sweeps.md", "developing.md"))
    setup = (ROOT / "setup.py").read_text()
    for exe in re.findall(r'"(\w+) = [\w.]+:main"', setup):
        assert f"`{exe}`" in text, exe


# The README's results table against the pages' verdicts.
# The composite page's claim lines: "for the **classifier-switched** run: holds in part (...)".
COMPOSITE_CLAIM = r"for the \*\*([\w' -]+)\*\*(?: run)?: (does not hold|holds in part|holds)"
CLASSES = {"confirmed": 1, "partly confirmed": 2, "not confirmed": 3,
           "holds": 1, "holds in part": 2, "does not hold": 3}
NOT_EVALUABLE = "not evaluable as stated"      # a claim the text does not give enough to test (Chapter 4)


def _section(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:] if end < 0 else text[start:end]


def _labelled_verdicts(page: str) -> list[tuple[str | None, int]]:
    """Rows `| (label) claim | verdict | ...` of a page's verdict table."""
    out = []
    for line in _section(page, "\n## Verdicts").split("\n"):
        cells = [c.strip() for c in line.split("|")]
        if len(cells) > 3 and (m := re.match(r"^(\([^)]+\))", cells[1])):
            # the verdict cell: "word", "**word**", or "**word** under the text's reading (OCR: ...); ..."
            word = re.match(r"\*{0,2}([a-z ]+?)\*{0,2}(?= under |$)", cells[2]).group(1)
            # not evaluable: no column of the README; the row's first cell names it (column 0)
            out.append((m.group(1), 0 if word == NOT_EVALUABLE else CLASSES[word]))
    return out


def _verdicts(name: str) -> list[tuple[str | None, int]]:
    page = (ROOT / "docs" / name).read_text()
    if name == "chapter4_arm_report.md":
        return [(None, CLASSES[re.search(r"\*\*Verdict: ([a-z ]+)\.\*\*", page).group(1)])]
    if name == "mapping/README.md":
        rows = [line.split("|") for line in _section(page, "\n## The dissertation's claims").split("\n")]
        # the verdict cell: "**holds in part** under the reading closest to the text (OCR: ...); ..."
        cells = [re.match(r"\*\*([a-z ]+)\*\*", r[2].strip()) for r in rows if len(r) > 3]
        return [(None, CLASSES[m.group(1)]) for m in cells if m and m.group(1) in CLASSES]
    if name == "composite_report.md":
        return [(None, CLASSES[v]) for _, v in re.findall(COMPOSITE_CLAIM, page)]
    return _labelled_verdicts(page)


def test_the_readme_results_are_the_pages_verdicts():
    rows = {}
    for line in README.split("\n"):
        if m := re.search(r"\]\(docs/([\w/]+\.md)\)", line):
            if line.startswith("| Ch."):
                rows[m.group(1)] = [c.strip() for c in line.split("|")[1:-1]]
    assert set(rows) == {"chapter3_report.md", "mapping/README.md", "composite_report.md",
                         "chapter4_report.md", "chapter4_arm_report.md", "chapter5_report.md"}
    for name, cells in rows.items():
        verdicts = _verdicts(name)
        assert verdicts, name
        filled = {i for i in (1, 2, 3) if cells[i]}
        assert filled == {v for _, v in verdicts if v}, f"{name}: the README's columns against the page's verdicts"
        for label, column in verdicts:
            if label is not None:
                where = [i for i in (0, 1, 2, 3) if label in cells[i]]
                assert where == [column], f"{name}: {label} belongs in column {column}, README has it in {where}"


def test_the_composite_row_names_which_run_holds():
    cells = next(line for line in README.split("\n") if "(docs/composite_report.md)" in line).split("|")
    page = (ROOT / "docs" / "composite_report.md").read_text()
    for run, verdict in re.findall(COMPOSITE_CLAIM, page):
        assert run in cells[1 + CLASSES[verdict]], run


def test_citation_file_cites_the_software_and_the_dissertation():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0"
    assert cff["type"] == "software"
    version = re.search(r'version="([^"]+)"', (ROOT / "setup.py").read_text()).group(1)
    assert cff["version"] == version
    assert f"<license>{cff['license']}</license>" in (ROOT / "package.xml").read_text()
    thesis = [r for r in cff["references"] if r["type"] == "thesis"]
    assert len(thesis) == 1 and thesis[0]["title"] in README


def test_the_folder_make_demo_writes_into_ships():
    """`make demo` plots to bags/demo.png, and the launcher refuses an output in a folder that
    does not exist (checked before the run), so bags/ must be there in a fresh clone."""
    assert "--plot bags/demo.png" in (ROOT / "Makefile").read_text()
    assert (ROOT / "bags" / "README.md").is_file()
