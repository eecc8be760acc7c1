"""The HTML book, built from the chapters the tests executed, and opened in Chromium."""

import functools
import http.server
import shutil
import threading

import pytest

from attainment_lite import booktools

from conftest import CHAPTERS, CI_BUILD, ROOT, run_chapter

HTML = CI_BUILD / "book" / "_build" / "html"
SCREENSHOTS = ROOT / "_build" / "screenshots"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="module")
def built_book(executed_chapters, chapter_runs):
    for chapter in CHAPTERS:
        if chapter not in executed_chapters:
            run_chapter(chapter, executed_chapters, chapter_runs)
    stage = booktools.stage_executed_book(ROOT, {c.relative_to(ROOT): p for c, p in executed_chapters.items()},
                                          CI_BUILD / "book")
    booktools.build_book(stage)
    return HTML


@pytest.mark.book
def test_book_builds_to_html_with_every_chapter(built_book):
    assert (built_book / "index.html").is_file()
    for chapter in CHAPTERS:
        page = built_book / chapter.relative_to(ROOT).with_suffix(".html")
        assert page.is_file(), f"no page for {chapter}"


@pytest.mark.book
def test_each_chapter_page_offers_a_plain_notebook_for_download(built_book):
    """A reader downloads the chapter as an .ipynb that opens in plain Jupyter (no jupytext), outputs included."""
    import re

    import nbformat

    for chapter in CHAPTERS:
        rel = chapter.relative_to(ROOT).with_suffix(".html")
        html = (built_book / rel).read_text()
        links = re.findall(r'<a href="([^"]+\.ipynb)"[^>]*class="[^"]*btn-download', html)
        assert links, f"{rel}: no .ipynb in the page's download menu"
        notebook = nbformat.read(str((built_book / rel).parent / links[0]), as_version=4)
        nbformat.validate(notebook)
        assert notebook.metadata["kernelspec"]["name"] == "python3", f"{rel}: the notebook names no python3 kernel"
        code = [c for c in notebook.cells if c.cell_type == "code"]
        assert code and any(c.get("outputs") for c in code), f"{rel}: the notebook has no executed code cells"


@pytest.fixture(scope="module")
def served(built_book):
    handler = functools.partial(_QuietHandler, directory=str(built_book))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


#: What a reader must not meet on a page: library noise, a traceback, NaN in a table, a figure shrunk
#: below half its drawn width (its fonts then read at under half their size).
_READER_CHECKS = """() => {
  const problems = [];
  const text = document.body.innerText;
  if (text.includes("pybullet build time")) problems.push("PyBullet's build banner is on the page");
  if (text.includes("Traceback (most recent call last)")) problems.push("a traceback is on the page");
  for (const td of document.querySelectorAll("table td")) {
    if (/^\\s*[+-]?nan\\s*$/i.test(td.innerText)) { problems.push("a table cell reads " + td.innerText.trim()); break; }
  }
  for (const img of document.querySelectorAll("main img")) {
    const alt = (img.getAttribute("alt") || "").trim();
    if (!alt || (!/\s/.test(alt) && (/\.(png|svg|jpe?g)$/i.test(alt) || alt.includes("/")))) {  // a path
      problems.push("an image's alt text is not words: " + JSON.stringify(alt)); break;
    }
  }
  for (const p of document.querySelectorAll("main p, main li")) {
    if (p.innerText.includes("{glue:")) { problems.push("a raw glue role is on the page"); break; }
  }
  for (const img of document.querySelectorAll(".cell_output img")) {
    const shown = img.getBoundingClientRect().width;
    if (img.naturalWidth > 0 && shown > 0 && shown < 0.5 * img.naturalWidth) {
      problems.push(`a figure is shown at ${Math.round(shown)} of its ${img.naturalWidth} px`);
    }
  }
  return problems;
}"""


@pytest.mark.book
def test_every_page_loads_in_chromium_without_errors(built_book, served):
    from playwright.sync_api import sync_playwright

    # Every page of the book; _static holds theme templates, not pages.
    pages = sorted(p.relative_to(built_book) for p in built_book.rglob("*.html") if "_static" not in p.parts)
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    problems = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
        )
        for rel in pages:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors = []
            page.on("pageerror", lambda exc, errors=errors: errors.append(f"JS error: {exc}"))
            page.on("requestfailed", lambda req, errors=errors: errors.append(f"failed to load {req.url}"))
            page.on("response", lambda r, errors=errors: r.status >= 400 and errors.append(f"HTTP {r.status} {r.url}"))
            page.goto(f"{served}/{rel.as_posix()}", wait_until="networkidle")
            broken = page.eval_on_selector_all(
                "img", "imgs => imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src)"
            )
            errors += [f"image did not load: {src}" for src in broken]
            errors += page.evaluate(_READER_CHECKS)
            page.screenshot(path=str(SCREENSHOTS / (rel.as_posix().replace("/", "__") + ".png")), full_page=True)
            page.close()
            problems += [f"{rel}: {e}" for e in errors]
        browser.close()
    assert not problems, "\n".join(problems)


@pytest.mark.book
def test_the_scorecard_page_shows_every_claim_with_its_verdict(built_book, served):
    """The reproduction scorecard as a reader sees it: one table row per claim, each with a coloured verdict,
    and the totals in the prose; a screenshot of the table is kept beside the pages'."""
    from playwright.sync_api import sync_playwright

    from attainment_lite.booktools.scorecard import ROWS, VERDICTS

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"],
        )
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(f"{served}/book/reproduction.html", wait_until="networkidle")
        table = page.locator("table.scorecard")
        assert table.count() == 1, "the scorecard page has no table.scorecard"
        rows = table.locator("tbody tr")
        assert rows.count() == len(ROWS)
        headers = [h.strip() for h in table.locator("thead th").all_inner_texts()]
        verdict_col = headers.index("verdict")
        agree_colours = {}
        for i in range(rows.count()):
            cell = rows.nth(i).locator("td").nth(verdict_col)
            assert cell.inner_text().strip() in VERDICTS
            colour = cell.evaluate("c => getComputedStyle(c).backgroundColor")
            assert colour not in ("rgba(0, 0, 0, 0)", "transparent"), f"row {i}: the verdict is not coloured"
            if ROWS[i].expected == "agrees":
                agree_colours.setdefault(ROWS[i].basis, set()).add(colour)
        # an agreement by construction is coloured apart from an independent one
        assert agree_colours["independent"].isdisjoint(agree_colours["by construction"])
        text = page.locator("main").inner_text()
        assert "agree independently" in text and "agree by construction" in text
        page.add_style_tag(content=".skip-link, .bd-header, .header-article { display: none !important; }")
        table.screenshot(path=str(SCREENSHOTS / "scorecard_table.png"))
        # On a phone every row stacks into a card: each verdict lies inside the screen, labelled.
        phone = browser.new_page(viewport={"width": 390, "height": 844})
        phone.goto(f"{served}/book/reproduction.html", wait_until="networkidle")
        cells = phone.locator("table.scorecard tbody tr td:nth-child(2)")
        for i in range(cells.count()):
            box = cells.nth(i).bounding_box()
            assert box is not None and box["x"] >= 0 and box["x"] + box["width"] <= 390 + 1, f"row {i}: {box}"
            assert cells.nth(i).get_attribute("data-label") == "verdict"
        phone.screenshot(path=str(SCREENSHOTS / "scorecard_390px.png"), full_page=True)
        browser.close()
