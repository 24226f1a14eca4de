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


def test_ci_runs_the_readme_commands():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "## Quick start" in ci and "ruff check" in ci


def test_readme_has_the_generated_results_block_with_every_metric():
    from exohand.testbed.experiments import COMPARISONS, RESULT_METRICS

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- reproduce:begin -->\n", 1)[1].split("<!-- reproduce:end -->", 1)[0]
    for m in RESULT_METRICS:
        assert f"| `{m}` |" in block
    assert block.count(" seeds (difference ") == len(COMPARISONS)
    ci = (ROOT / ".ci" / "run").read_text()
    assert "reproduce --markdown --results exohand-results/reproduce/results.json" in ci
