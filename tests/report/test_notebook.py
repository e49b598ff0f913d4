"""isolator.report.notebook: the fig06 papermill template executed, and executed notebooks rendered."""

from __future__ import annotations

import ast
import base64
import hashlib
from pathlib import Path

import nbformat
import numpy as np
import pytest

from isolator.report.notebook import (
    HIDE_INPUT_TAGS,
    KERNEL,
    REMOVE_CELL_TAGS,
    execute_notebook,
    notebook_section,
    render_output,
)
from isolator.stiffness import balanced_angle_deg

from .conftest import FIG06_PARAMETERS, PNG_MAGIC, TEMPLATE_NB, require_kernel

# -------------------------------------------------------------------------------------------------
# the notebook template and its execution


def test_template_has_parameters_cell_and_no_outputs():
    nb = nbformat.read(TEMPLATE_NB, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", [])
    assigned = {t.id for n in ast.parse(code[0].source).body if isinstance(n, ast.Assign) for t in n.targets}
    assert assigned == set(FIG06_PARAMETERS)
    assert all(c.outputs == [] and c.execution_count is None for c in code)
    assert all("hide-input" in c.metadata.get("tags", []) for c in code[1:])


def test_fig06_writes_png_and_svg(fig06):
    png = Path(fig06["out_png"]).read_bytes()
    assert png.startswith(PNG_MAGIC)
    svg = Path(fig06["out_svg"]).read_text(encoding="utf-8")
    assert "<svg" in svg and "</svg>" in svg
    nb = nbformat.read(fig06["executed"], as_version=4)
    shown = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(shown) == 1
    assert base64.b64decode(shown[0]["data"]["image/png"]) == png


def test_fig06_interpolated_crossing_matches_eq44(fig06):
    nb = nbformat.read(fig06["executed"], as_version=4)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    line = next(ln for ln in text.splitlines() if ln.startswith("theta where r_k2 = 1"))
    crossing = float(line.split(":")[1].strip().rstrip("°"))
    # 1-degree samples of r_k2 = (2/3) cot(theta): the linear-interpolation error bound h^2 f''/(8 |f'|)
    # at theta* is 0.0066 deg, and the printed value has 4 decimals
    np.testing.assert_allclose(crossing, balanced_angle_deg(), rtol=0, atol=0.0067 + 5e-5)


def _tiny_template(path: Path, body: str) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": KERNEL, "language": "python", "display_name": KERNEL}
    nb.metadata["language_info"] = {"name": "python"}
    nb.cells = [
        nbformat.v4.new_code_cell("out = 'x.txt'", metadata={"tags": ["parameters"]}),
        nbformat.v4.new_code_cell(body),
    ]
    nbformat.write(nb, path)
    return path


def test_execute_notebook_refuses_a_missing_template_and_missing_outputs(tmp_path):
    with pytest.raises(ValueError, match="is not a file"):
        execute_notebook(tmp_path / "absent.ipynb", tmp_path / "out.ipynb", {}, cwd=tmp_path)
    assert not (tmp_path / "out.ipynb").exists()
    require_kernel()
    template = _tiny_template(tmp_path / "t.ipynb", "open(out, 'w').write('written')")
    executed = tmp_path / "nb" / "t.ipynb"
    declared = tmp_path / "sub" / "y.txt"
    with pytest.raises(RuntimeError, match="did not write the declared outputs"):
        execute_notebook(template, executed, {"out": "sub/x.txt"}, outputs=[executed, declared], cwd=tmp_path)
    assert (tmp_path / "sub" / "x.txt").read_text() == "written"  # ran in cwd, parameter injected
    execute_notebook(template, executed, {"out": "sub/y.txt"}, outputs=[executed, declared], cwd=tmp_path)
    assert declared.read_text() == "written" and executed.is_file()


# -------------------------------------------------------------------------------------------------
# rendering


def test_render_output_kinds():
    stream = render_output({"output_type": "stream", "name": "stdout", "text": ["a < b\n"]})
    assert stream == '<pre class="stream stdout">a &lt; b\n</pre>'
    err = render_output(
        {"output_type": "error", "ename": "ValueError", "evalue": "bad", "traceback": ["\x1b[31mline 1\x1b[0m"]}
    )
    assert "ValueError: bad" in err and "\x1b" not in err and "line 1" in err
    png = b"\x89PNG\r\n\x1a\nfake"
    b64 = base64.b64encode(png).decode("ascii")
    out = {"output_type": "display_data", "data": {"image/png": b64, "text/plain": "<Figure size 640x480 with 1 Axes>"}}
    assert (
        render_output(out)
        == f'<img class="output-image" alt="&lt;Figure size 640x480 with 1 Axes&gt;" src="data:image/png;base64,{b64}">'
    )
    shown = {hashlib.sha256(png).hexdigest(): "Fig. 6"}
    assert render_output(out, shown) == '<p class="note">(figure shown above: Fig. 6)</p>'
    # an svg is embedded base64-encoded; html is trusted as is; unknown output types give nothing
    svg = render_output({"output_type": "execute_result", "data": {"image/svg+xml": "<svg/>"}})
    assert svg.endswith('src="data:image/svg+xml;base64,' + base64.b64encode(b"<svg/>").decode() + '">')
    assert render_output({"output_type": "display_data", "data": {"text/html": "<b>x</b>"}}) == (
        '<div class="output-html"><b>x</b></div>'
    )
    assert render_output({"output_type": "unknown"}) == ""


def test_notebook_section_title_tags_and_anchor(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("# My title\nSome *text*."),
        nbformat.v4.new_code_cell("p = 1", metadata={"tags": ["parameters"]}),
        nbformat.v4.new_code_cell(
            "secret_source()",
            metadata={"tags": ["hide-input"]},
            outputs=[nbformat.v4.new_output("stream", name="stdout", text="shown output")],
        ),
        nbformat.v4.new_code_cell("visible_source()"),
        nbformat.v4.new_markdown_cell("dropped", metadata={"tags": ["remove-cell"]}),
    ]
    path = tmp_path / "my nb.ipynb"
    nbformat.write(nb, path)
    sec = notebook_section(path)
    assert sec["title"] == "My title" and sec["anchor"] == "nb-my-nb" and sec["path"] == str(path)
    body = sec["html"]
    assert "<em>text</em>" in body and "shown output" in body and "visible_source()" in body
    assert "secret_source" not in body and "p = 1" not in body and "dropped" not in body and "My title" not in body
    assert "hide-input" in HIDE_INPUT_TAGS and "parameters" in REMOVE_CELL_TAGS
    # headings nest under the report's: h2 of the notebook becomes h5 with offset 3, never beyond h6
    nb.cells.append(nbformat.v4.new_markdown_cell("## Part\n\n##### Deep"))
    nbformat.write(nb, path)
    nested = notebook_section(path, heading_offset=3)["html"]
    assert "<h5" in nested and "</h5>" in nested and "<h6" in nested and "<h2" not in nested
    assert "<h2" in notebook_section(path)["html"]


def test_hidden_code_and_parameters_not_shown(report):
    text = report["html"]
    assert 'matplotlib.use("agg")' not in text and "matplotlib.use(&#34;agg&#34;)" not in text
    assert "injected-parameters" not in text and "ratio_curve =" not in text
    assert "θ* (Eq. 44, sizing)" in text or "theta* (Eq. 44, sizing)" in text  # stream output kept
    assert "key-numbers" in text  # the table output kept


def test_images_embedded_as_data_uris_once(report, fig06):
    imgs = [a["src"] for t, a in report["parsed"].tags if t == "img"]
    assert imgs and all(s.startswith("data:image/") for s in imgs)
    png = Path(fig06["out_png"]).read_bytes()
    embedded = [base64.b64decode(s.split(",", 1)[1]) for s in imgs if s.startswith("data:image/png;base64,")]
    assert embedded.count(png) == 1  # the notebook's copy of the figure is replaced by a pointer
    assert "(figure shown above: Fig. 6)" in report["html"]
