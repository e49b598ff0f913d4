"""Notebooks of the workflow: executing a papermill template, and rendering an executed one as HTML.

A figure rule's notebook template has a cell tagged ``parameters``; :func:`execute_notebook` injects the
rule's parameters (paths relative to the project root, the kernel's working directory) and checks that
the notebook wrote every declared output. The kernel is the named kernel :data:`KERNEL`, registered in
the venv by the Makefile (``python -m ipykernel install --sys-prefix --name isolator``).

:func:`notebook_section` renders an executed notebook for the report: markdown cells as HTML (math left
as LaTeX text), code cells' outputs with images as ``data:`` URIs, code hidden where tagged
:data:`HIDE_INPUT_TAGS`, cells tagged :data:`REMOVE_CELL_TAGS` left out.
"""

from __future__ import annotations

import base64
import hashlib
import html
import logging
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "KERNEL",
    "HIDE_INPUT_TAGS",
    "REMOVE_CELL_TAGS",
    "execute_notebook",
    "render_output",
    "markdown_html",
    "notebook_section",
]

#: The Jupyter kernel the workflow's notebooks run in (registered by the Makefile).
KERNEL = "isolator"
#: Code cells with one of these tags show their outputs but not their source.
HIDE_INPUT_TAGS = frozenset({"hide-input", "remove-input"})
#: Cells with one of these tags are left out entirely (papermill's parameter cells carry no output).
REMOVE_CELL_TAGS = frozenset({"remove-cell", "parameters", "injected-parameters"})

# Output MIME types in order of preference (first present wins).
_MIME_ORDER = (
    "image/svg+xml",
    "image/png",
    "image/jpeg",
    "text/html",
    "text/markdown",
    "text/latex",
    "text/plain",
)
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_HEADING = re.compile(r"<(/?)h([1-6])(?=[\s>])", re.IGNORECASE)


def execute_notebook(
    template: str | os.PathLike[str],
    executed: str | os.PathLike[str],
    parameters: Mapping[str, Any],
    outputs: Sequence[str | os.PathLike[str]] = (),
    cwd: str | os.PathLike[str] = ".",
    kernel: str = KERNEL,
    log: logging.Logger | None = None,
) -> None:
    """Execute a papermill notebook template into ``executed``.

    Parameters
    ----------
    template : path
        The notebook template, with a cell tagged ``parameters``.
    executed : path
        The executed notebook to write.
    parameters : mapping
        Injected after the ``parameters`` cell (paths relative to ``cwd``).
    outputs : sequence of path
        Files the notebook must write besides ``executed`` (may include it); their directories are
        created first.
    cwd : path
        The kernel's working directory (the project root, Snakemake's working directory).
    kernel : str
        Name of the Jupyter kernel.
    log : logging.Logger, optional
        Where to log what runs (papermill logs the cell outputs to the ``papermill`` logger).

    Raises
    ------
    ValueError
        ``template`` is not a file (before anything runs).
    RuntimeError
        The notebook ran but did not write one of ``outputs``.
    """
    if not Path(template).is_file():
        raise ValueError(f"notebook template {template} is not a file")
    import papermill

    log = log or logging.getLogger("isolator.notebook")
    root = Path(cwd).resolve()
    parameters = dict(parameters)
    log.info("%s -> %s (kernel %s, cwd %s)", template, executed, kernel, root)
    log.info("parameters %s", parameters)
    files = list(dict.fromkeys(str(p) for p in [executed, *outputs]))
    for out in files:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
    papermill.execute_notebook(
        str(template),
        str(executed),
        parameters=parameters,
        kernel_name=kernel,
        cwd=str(root),
        log_output=True,
        progress_bar=False,
    )
    missing = [p for p in files if not Path(p).is_file()]
    if missing:
        raise RuntimeError(f"notebook {template} ran but did not write the declared outputs {missing}")
    log.info("wrote %s", files)


def _text(value: Any) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def _data_uri(mime: str, data: Any) -> str:
    if mime == "image/svg+xml":
        payload = base64.b64encode(_text(data).encode("utf-8")).decode("ascii")
    else:  # nbformat stores binary images base64-encoded already
        payload = re.sub(r"\s+", "", _text(data))
    return f"data:{mime};base64,{payload}"


def render_output(output: Mapping[str, Any], shown_images: Mapping[str, str] | None = None) -> str:
    """HTML of one notebook output (nbformat v4); images become ``data:`` URIs.

    ``shown_images`` maps the sha256 of a PNG already shown elsewhere in the report to its label; such an
    image is replaced by a one-line pointer instead of being embedded twice.
    """
    kind = output.get("output_type")
    if kind == "stream":
        name = output.get("name", "stdout")
        return f'<pre class="stream {html.escape(name)}">{html.escape(_text(output.get("text", "")))}</pre>'
    if kind == "error":
        tb = _ANSI.sub("", "\n".join(output.get("traceback", [])))
        head = f"{output.get('ename', 'Error')}: {output.get('evalue', '')}"
        return f'<pre class="error">{html.escape(head)}\n{html.escape(tb)}</pre>'
    if kind in ("display_data", "execute_result"):
        data = output.get("data", {})
        for mime in _MIME_ORDER:
            if mime not in data:
                continue
            if mime == "image/png" and shown_images:
                digest = hashlib.sha256(base64.b64decode(re.sub(r"\s+", "", _text(data[mime])))).hexdigest()
                if digest in shown_images:
                    return f'<p class="note">(figure shown above: {html.escape(shown_images[digest])})</p>'
            if mime.startswith("image/"):
                alt = _text(data.get("text/plain", "figure"))
                alt = "figure" if re.fullmatch(r"<.* object( at 0x[0-9a-f]+)?>", alt.strip()) else alt
                alt = html.escape(alt)
                return f'<img class="output-image" alt="{alt}" src="{_data_uri(mime, data[mime])}">'
            if mime == "text/html":
                return f'<div class="output-html">{_text(data[mime])}</div>'
            if mime == "text/markdown":
                return f'<div class="output-markdown">{markdown_html(_text(data[mime]))}</div>'
            return f'<pre class="output-text">{html.escape(_text(data[mime]))}</pre>'
        return ""
    return ""


def markdown_html(text: str) -> str:
    """Markdown as HTML (mistune, through nbconvert's filter; math stays LaTeX text)."""
    from nbconvert.filters.markdown_mistune import markdown2html_mistune

    return markdown2html_mistune(text)


def _tags(cell: Mapping[str, Any]) -> set[str]:
    return set(cell.get("metadata", {}).get("tags", []))


def notebook_section(
    path: str | os.PathLike[str], shown_images: Mapping[str, str] | None = None, heading_offset: int = 0
) -> dict[str, str]:
    """Title, anchor and body HTML of one executed notebook (``shown_images``: see :func:`render_output`).

    ``heading_offset`` demotes the notebook's headings (``h1`` becomes ``h{1 + offset}``, at most ``h6``)
    so that they nest under the report heading the notebook is shown below.

    Markdown cells are rendered (math left as LaTeX text); code cells show their outputs, and their
    source unless tagged with one of :data:`HIDE_INPUT_TAGS`; cells tagged with one of
    :data:`REMOVE_CELL_TAGS` are dropped.
    """
    import nbformat

    nb = nbformat.read(path, as_version=4)
    stem = Path(path).stem
    title = stem
    parts: list[str] = []
    for cell in nb.cells:
        tags = _tags(cell)
        if tags & REMOVE_CELL_TAGS:
            continue
        if cell.cell_type == "markdown":
            src = _text(cell.source)
            if title == stem:
                m = re.match(r"\s*#\s+(.+)", src)
                if m:
                    title = m.group(1).strip()
                    src = src[m.end() :]
            parts.append(f'<div class="cell markdown">{markdown_html(src)}</div>')
        elif cell.cell_type == "code":
            body = []
            if not tags & HIDE_INPUT_TAGS and cell.source.strip():
                body.append(f'<pre class="input"><code>{html.escape(_text(cell.source))}</code></pre>')
            body += [render_output(o, shown_images) for o in cell.get("outputs", [])]
            body = [b for b in body if b]
            if body:
                parts.append('<div class="cell code">' + "\n".join(body) + "</div>")
    anchor = "nb-" + re.sub(r"[^A-Za-z0-9_-]+", "-", stem)
    body = "\n".join(parts)
    if heading_offset:
        body = _HEADING.sub(lambda m: f"<{m.group(1)}h{min(6, int(m.group(2)) + heading_offset)}", body)
    return {"title": title, "anchor": anchor, "path": str(path), "html": body}
