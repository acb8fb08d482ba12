"""JUnit XML of a sweep: one test case per cell (a CI shows which values fail)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from trotcli.sweep.cells import Cell
from trotcli.sweep.verdict import Verdict


def label(c: Cell) -> str:
    vals = " ".join(f"{k}={v}" for k, v in c.values.items())
    return " ".join(x for x in (vals, c.engine, f"seed={c.seed}") if x)


def junit_xml(name: str, cells: list[Cell], results: dict, verdicts: dict[str, Verdict]) -> str:
    root = ET.Element("testsuites")
    suite = ET.SubElement(root, "testsuite", name=f"trot sweep {name}")
    n = fails = skipped = 0
    total = 0.0
    for c in cells:
        r, v = results.get(c.id), verdicts.get(c.id)
        wall = float(r.get("wall") or 0.0) if r else 0.0
        total += wall
        n += 1
        case = ET.SubElement(
            suite, "testcase", classname=f"trot.sweep.{c.mission_name}", name=label(c),
            time=f"{wall:.3f}",
        )  # fmt: skip
        if r is None or v is None:
            skipped += 1
            ET.SubElement(case, "skipped", message="not run (the sweep was stopped)")
            continue
        if not v.passed:
            fails += 1
            lines = (
                []
                if r["status"] == "done"
                else [f"status {r['status']}: {r.get('error') or r.get('reason', '')}"]
            )
            for e, val, _ in v.failed_checks:
                got = "missing" if val is None else f"{val:.6g}"
                lines.append(f"{e.metric} = {got}, expected {e.describe()}")
            msg = lines[0] if lines else "failed"
            ET.SubElement(case, "failure", message=msg).text = "\n".join(
                [*lines, f"log: {r['log']}"]
            )
        ET.SubElement(case, "system-out").text = f"cell {c.id}\nlog: {r['log']}"
    for el in (root, suite):
        el.set("tests", str(n))
        el.set("failures", str(fails))
    suite.set("errors", "0")
    suite.set("skipped", str(skipped))
    suite.set("time", f"{total:.3f}")
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode")
