"""The README's Python example runs as printed."""

import os
import re


def test_the_readme_example_runs(root, capsys):
    text = (root / "README.md").read_text()
    section = text.split("## Python: `import wasn`", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) <= 12
    cwd = os.getcwd()
    os.chdir(root)
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert "0.73" in capsys.readouterr().out
