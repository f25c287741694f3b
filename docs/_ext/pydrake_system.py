"""Sphinx directive ``pydrake_system``: a system's ports drawn as a table.

Drake documents a system's ports with a short YAML block; ej-drake's systems do
the same in their docstrings::

    .. pydrake_system::

        name: MotorSide
        input_ports:
        - state_and_torque
        - external_torque (optional; zero when unconnected)
        output_ports:
        - spring_torque

Each port is a name, optionally followed by a remark (the rest of the line). The
directive renders a three-column table: input ports on the left, the system's
name in the middle, output ports on the right. Docutils nodes only, so every
builder renders it. A block that does not parse is a warning naming the line
(the docs build runs with warnings as errors).
"""

from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import Directive

KEYS = ("name", "input_ports", "output_ports")


class SystemBlockError(ValueError):
    """The block is not of the form the module docstring shows."""


def parse_block(lines):
    """{"name": str, "input_ports": [str], "output_ports": [str]} from the block's
    lines: ``name: X``, ``input_ports:`` / ``output_ports:`` each followed by
    ``- port`` items (either list may be missing or empty)."""
    out = {"name": None, "input_ports": [], "output_ports": []}
    current = None
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("- "):
            if current is None:
                raise SystemBlockError(
                    f"line {number}: a port '{line}' before input_ports: or output_ports:"
                )
            out[current].append(line[2:].strip())
            continue
        key, sep, value = line.partition(":")
        key = key.strip()
        if not sep or key not in KEYS:
            raise SystemBlockError(
                f"line {number}: '{line}' (expected one of "
                f"{', '.join(k + ':' for k in KEYS)} or '- port')"
            )
        value = value.strip()
        if key == "name":
            if not value:
                raise SystemBlockError(f"line {number}: name: is empty")
            out["name"] = value
            current = None
        else:
            if value not in ("", "[]"):
                raise SystemBlockError(
                    f"line {number}: list the ports below {key}: as '- port' lines"
                )
            current = key
    if out["name"] is None:
        raise SystemBlockError("no name: line")
    return out


def split_port(text):
    """(port name, remark) of a port line: ``external_torque (optional)`` ->
    ("external_torque", "(optional)")."""
    name, _, rest = text.partition(" ")
    return name, rest.strip()


def _port_paragraph(text):
    para = nodes.paragraph()
    if not text:
        return para
    name, remark = split_port(text)
    para += nodes.literal(name, name)
    if remark:
        para += nodes.Text(" " + remark)
    return para


def system_table(block):
    """The docutils table of a parsed block (module docstring)."""
    inputs, outputs = block["input_ports"], block["output_ports"]
    rows = max(len(inputs), len(outputs), 1)
    table = nodes.table(classes=["pydrake-system"])
    group = nodes.tgroup(cols=3)
    table += group
    for width in (40, 20, 40):
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    header = nodes.row()
    for title in ("input ports", "system", "output ports"):
        entry = nodes.entry()
        entry += nodes.paragraph(text=title)
        header += entry
    head += header
    group += head
    body = nodes.tbody()
    for k in range(rows):
        row = nodes.row()
        cell = nodes.entry()
        cell += _port_paragraph(inputs[k] if k < len(inputs) else "")
        row += cell
        if k == 0:
            name = nodes.entry(morerows=rows - 1, classes=["pydrake-system-name"])
            para = nodes.paragraph()
            para += nodes.strong(block["name"], block["name"])
            name += para
            row += name
        cell = nodes.entry()
        cell += _port_paragraph(outputs[k] if k < len(outputs) else "")
        row += cell
        body += row
    group += body
    return table


class PydrakeSystem(Directive):
    """``.. pydrake_system::`` with the YAML-like block as content."""

    has_content = True

    def run(self):
        try:
            block = parse_block(self.content)
        except SystemBlockError as err:
            return [self.state_machine.reporter.warning(f"pydrake_system: {err}", line=self.lineno)]
        return [system_table(block)]


def setup(app):
    app.add_directive("pydrake_system", PydrakeSystem)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
