"""README's example runs as printed and means what it says."""

import re
from pathlib import Path

import torch

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_program_is_the_library_program():
    import ast
    import inspect

    from ppl_ige.goals import goal_model

    def body(source: str) -> str:
        fn = ast.parse(source).body[0]
        docstring = lambda n: isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)
        # the library checks the user's scene at the boundary (protocols.require): not the program
        check = lambda n: (isinstance(n, ast.Expr) and isinstance(n.value, ast.Call)
                           and getattr(n.value.func, "id", None) == "require")
        statements = [n for n in fn.body if not docstring(n) and not check(n)]
        return ast.dump(ast.Module(body=statements[:2], type_ignores=[]))     # the goal and its observation

    assert body(_python_blocks()[0]) == body(inspect.getsource(goal_model))


def test_the_readme_example_runs_and_finds_the_target():
    namespace = {}
    exec(compile(_python_blocks()[1], str(README), "exec"), namespace)
    probs = namespace["posterior"].step_probs("goal")
    assert probs.shape == (120, 16)
    torch.testing.assert_close(probs.sum(-1), torch.ones(120, dtype=probs.dtype))
    assert int(probs[-1].argmax()) == 13 and float(probs[-1, 13]) > 0.99
