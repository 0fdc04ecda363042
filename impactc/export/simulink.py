"""The Simulink artifacts: the S-functions' port layout and the .slx library (an OPC package).

The .slx parts are rendered from our own templates, parsed and re-serialized with lxml (so
each part is well-formed XML), and zipped deterministically: fixed timestamps, sorted parts.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

from lxml import etree

SLX_PARTS = [("[Content_Types].xml", "simulink/slx/content_types.xml.j2"),
             ("_rels/.rels", "simulink/slx/rels.xml.j2"),
             ("metadata/coreProperties.xml", "simulink/slx/core_properties.xml.j2"),
             ("simulink/blockdiagram.xml", "simulink/slx/blockdiagram.xml.j2")]
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def port(name: str, width: int, doc: str, pool: str | None = None, index: int = 0) -> dict:
    return {"name": name, "width": width, "doc": doc, "pool": pool, "index": index}


def sfunction_view(v: dict[str, Any]) -> dict[str, Any]:
    """Ports of the MPC block, in a stable documented order."""
    inputs = []
    if v["x_current"]:
        inputs.append(port("x_current", v["nx"], "the measured state", "x_current"))
    for p in v["parameters"]:
        if p["name"] != v["x_current"]:
            width = p["rows"] * p["cols"] * p["copies"]
            doc = f"parameter {p['name']} ({p['rows']}x{p['cols']}" + \
                (f", {p['copies']} grid points)" if p["copies"] > 1 else ")")
            inputs.append(port(p["name"], width, doc, p["name"]))
    inputs.append(port("start", 1, "0 hot start (default), 1 cold start, 2 fresh start"))
    for i, item in enumerate(inputs):
        item["index"] = i
    outputs = [port("u_opt(0)", v["nu"], "the first control"),
               port("x_opt", v["nx"] * (v["N"] + 1), "the predicted states, stage by stage"),
               port("u_opt", v["nu"] * v["N"], "the predicted controls, stage by stage"),
               port("status", 3, "status, iterations, solve time [s]")]
    return {"inputs": inputs, "outputs": outputs, "start_port": len(inputs) - 1}


def slx_blocks(v: dict[str, Any]) -> list[dict[str, Any]]:
    name, ts = v["name"], repr(v["sample_time"])
    x0 = "[" + " ".join(repr(float(x)) for x in v["x_current_default"]) + "]"
    sample = {"name": "Ts", "prompt": "Sample time [s]", "value": ts}
    sfun = v["sfun"]
    return [
        {"title": f"{name} MPC", "function": f"{name}_sfunction", "parameters": [sample],
         "inputs": sfun["inputs"], "outputs": sfun["outputs"],
         "description": f"MPC controller {name}: solves the OCP every sample."},
        {"title": f"{name} plant", "function": f"{name}_plant_sfunction",
         "parameters": [sample, {"name": "x0", "prompt": "Initial state", "value": x0}],
         "inputs": [port("u", v["nu"], "")], "outputs": [port("x", v["nx"], "")],
         "description": f"The model of {name} over one sample time."},
        {"title": f"{name} cost", "function": f"{name}_cost_sfunction", "parameters": [sample],
         "inputs": [port("x_opt", v["nx"] * (v["N"] + 1), ""),
                    port("u_opt", v["nu"] * v["N"], "")],
         "outputs": [port("objective", 1, "")],
         "description": f"The objective of {name} for given trajectories."},
    ]


def write_slx(environment: Any, v: dict[str, Any], path: Path) -> None:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for part, template in sorted(SLX_PARTS):
            text = environment.get_template(template).render(**v)
            root = etree.fromstring(text.encode("utf-8"))
            data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            info = zipfile.ZipInfo(part, date_time=ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, data)
