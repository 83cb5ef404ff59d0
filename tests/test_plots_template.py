"""`dvc plots show` renders offline: the HTML template DVC is given carries vega, vega-lite and vega-embed.

The committed template is checked against its manifest (versions, licences, a hash of every
inlined library) and against what dvc-render would load from its CDN, so an upgraded dvc-render
that wants other versions fails here with the command that rebuilds the template.
"""

from __future__ import annotations

import configparser
import hashlib
import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("build_plots_template", ROOT / "scripts" / "build_plots_template.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)

TEMPLATE = build.TEMPLATE.read_text(encoding="utf-8")
MANIFEST = json.loads(build.MANIFEST.read_text(encoding="utf-8"))
BLOCK = re.compile(r'<script data-package="([^"]+)">\n(.*?)\n</script>', re.S)


def test_the_template_inlines_the_three_libraries_at_their_pinned_versions():
    blocks = dict(BLOCK.findall(TEMPLATE))
    assert list(blocks) == [f"{n}@{v}" for n, v, _, _ in build.PACKAGES] == ["vega@5.20.2", "vega-lite@5.2.0", "vega-embed@6.18.2"]
    for entry in MANIFEST["packages"]:
        code = blocks[f"{entry['name']}@{entry['version']}"]
        assert len(code) > 50_000, entry["name"]  # the library itself, not a stub
        assert hashlib.sha256(code.encode("utf-8")).hexdigest() == entry["sha256_of_file"]
        assert entry["license"] == "BSD-3-Clause" and entry["integrity"].startswith("sha512-")
    assert 'var e="5.20.2"' in blocks["vega@5.20.2"] and 'var n="5.2.0"' in blocks["vega-lite@5.2.0"]


def test_the_template_loads_nothing_and_keeps_dvcs_cdn_tags_out():
    assert "{plot_divs}" in TEMPLATE and "{refresh_tag}" in TEMPLATE
    assert "{scripts}" not in TEMPLATE  # where DVC would put its CDN <script src=...> tags
    assert not re.search(r"<script[^>]*\ssrc=|<link\b", TEMPLATE)
    assert TEMPLATE.count("<script") == 3
    assert TEMPLATE.count("Redistribution and use in source and binary forms") == 3  # each BSD licence travels along


def test_the_pins_are_the_versions_dvc_render_asks_its_cdn_for():
    from dvc_render.vega import VegaRenderer

    wanted = dict(re.findall(r"npm/([a-z-]+)@([\d.]+)", VegaRenderer.SCRIPTS))
    pinned = {n: v for n, v, _, _ in build.PACKAGES}
    assert pinned == wanted, "dvc-render changed its vega versions: update PACKAGES and run scripts/build_plots_template.py"


def test_dvc_is_configured_to_use_it():
    config = configparser.ConfigParser()
    config.read(ROOT / ".dvc" / "config")
    path = (ROOT / ".dvc" / config["plots"]["html_template"].strip('"')).resolve()
    assert path == build.TEMPLATE.resolve()


def test_a_page_dvc_renders_with_it_has_the_plot_and_no_cdn(tmp_path):
    from dvc_render import VegaRenderer, render_html

    points = [{"max_depth": d, "overall_accuracy": a, "rev": "workspace"} for d, a in ((1, 0.5), (10, 0.98))]
    renderer = VegaRenderer(points, "depth.csv", x="max_depth", y="overall_accuracy")
    out = Path(render_html([renderer], tmp_path / "index.html", html_template=build.TEMPLATE))
    page = out.read_text(encoding="utf-8")
    assert "cdn.jsdelivr" not in page and "vegaEmbed('#" in page and '"overall_accuracy": 0.98' in page
    assert page.index('data-package="vega-embed@6.18.2"') < page.index("vegaEmbed('#")
