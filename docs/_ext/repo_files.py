"""Links from the docs to Markdown files of the repository outside docs/.

The pages link repository files by relative path (``../README.md``,
``../models/README.md``), so that the links work where the Markdown is read as it
is. MyST turns a link to any other existing file (``.py``, ``.yaml``) into a
download link (the file is copied into the build's ``_downloads/``); a ``.md``
link it takes for a page of the docs and warns that there is none. This extension
turns exactly those links, to an existing ``.md`` file outside the docs folder,
into download links too, before Sphinx collects the downloads. A link to a page
or file that does not exist still warns.
"""

from __future__ import annotations

import os
from pathlib import Path

from sphinx import addnodes


def _outside_markdown(env, node):
    """The existing ``.md`` file outside the docs a MyST page link points at, or None."""
    if node.get("reftype") != "myst" or node.get("refdomain") != "doc":
        return None
    docname = node.get("reftarget", "")
    if not docname or docname in env.found_docs:
        return None
    srcdir = Path(env.srcdir).resolve()
    path = Path(docname)
    if not path.is_absolute():
        path = srcdir / path
    path = path.with_name(path.name + ".md").resolve()
    if not path.is_file() or srcdir in path.parents:
        return None
    return path


def markdown_downloads(app, doctree):
    env = app.env
    page = Path(env.doc2path(env.docname)).parent
    for node in list(doctree.findall(addnodes.pending_xref)):
        path = _outside_markdown(env, node)
        if path is None:
            continue
        if node.get("reftargetid"):
            continue  # an anchor in a file that is not a page: leave the warning
        download = addnodes.download_reference(
            refdomain=None,
            reftarget=os.path.relpath(path, page),
            refdoc=env.docname,
            reftype="myst",
            refexplicit=node.get("refexplicit", True),
        )
        download["classes"] = list(node.get("classes", [])) + ["download"]
        download += node.children
        node.replace_self(download)


def setup(app):
    # Before the download collector (priority 500) reads the doctree.
    app.connect("doctree-read", markdown_downloads, priority=100)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
