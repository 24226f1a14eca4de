import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_quick_start_is_two_commands_in_one_bash_block():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, re.S)
    assert len(blocks) == 1
    commands = [line for line in blocks[0].splitlines() if line.strip()]
    assert len(commands) == 2
    assert "exohand" in commands[0] and "pip install" in commands[0]
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_commands_the_contract_and_the_docs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "## Quick start" in ci and "ruff check" in ci
    assert ".venv/bin/lint-imports" in ci and "mkdocs build --strict" in ci


def test_readme_is_short_and_starts_with_what_the_library_is_for():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    first_screen = " ".join(text.splitlines()[:12])
    assert "fingertip forces" in first_screen and "researchers" in first_screen
    picture = re.search(r"!\[[^\]]*\]\((?P<path>[^)]+\.png)\)", text, re.S)
    assert picture and (ROOT / picture["path"]).is_file()


def test_results_page_has_the_generated_block_with_every_metric():
    from exohand.testbed.experiments import COMPARISONS, RESULT_METRICS

    text = (ROOT / "docs" / "results.md").read_text()
    block = text.split("<!-- reproduce:begin -->\n", 1)[1].split("<!-- reproduce:end -->", 1)[0]
    for m in RESULT_METRICS:
        assert f"| `{m}` |" in block
    for better, worse in COMPARISONS:  # each comparison one line: a win count or a tie
        assert (f"- `{better}` is lower than `{worse}` in " in block
                or f"- `{better}` equals `{worse}` in all " in block), better
    ci = (ROOT / ".ci" / "run").read_text()
    assert "reproduce --markdown --results" in ci


def test_readme_headline_holds_every_metric_the_seed_reports():
    from exohand.testbed.experiments import _DESCRIPTIONS, RESULT_METRICS

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- headline:begin -->\n", 1)[1].split("<!-- headline:end -->", 1)[0]
    rows = [ln for ln in block.splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    with_paper = [m for m in RESULT_METRICS if _paper_value(m) is not None]
    assert [r.split(" | ")[0][2:] for r in rows] == [_DESCRIPTIONS[m] for m in with_paper]
    assert "reproduce --markdown --headline --results" in (ROOT / ".ci" / "run").read_text()


def _paper_value(metric):
    from exohand.testbed.task import testbed_tasks

    papers = {}
    for task in testbed_tasks():
        papers.update(task.paper)
    return papers.get(metric)
