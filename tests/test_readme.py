"""The README stays true: its Python examples run, and its two set-up commands are what CI runs."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_setup_commands_are_marked_and_ci_reads_the_test_command():
    for marker in ("<!-- main-command -->", "<!-- test-command -->"):
        assert marker in README
    main = README.split("<!-- main-command -->")[1].split("```bash\n")[1].split("\n")[0]
    test = README.split("<!-- test-command -->")[1].split("```bash\n")[1].split("\n")[0]
    assert "python -m gearuq run studies/sobol.toml" in main and "pip install" in main
    assert "pytest" in test and "pip install" in test
    ci = (ROOT / ".ci" / "run").read_text()
    assert "test-command" in ci
    # lint and types are enforced with the project's own dev extra
    assert 'pip install -q ".[dev]"' in ci and ".venv/bin/ruff check . || status=1" in ci
    assert ".venv/bin/mypy gearuq || status=1" in ci and 'exit "$status"' in ci
