"""The self-contained HTML report of :func:`epicycle.cli.reproduce.reproduce` (figures embedded, no
network), with PNG and SVG files of every figure and the data beside it."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

from epicycle.strict_json import dumps

__all__ = ["write_report"]

_CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #bbb;padding:4px 8px;vertical-align:top}
th{background:#eee}.agrees{background:#dfd}.differs{background:#ffd}.cannot{background:#fdd}
figure{margin:2em 0}figcaption{font-size:90%;color:#444}img{max-width:100%}"""

# records, in the page itself, whether every image decoded and whether a script error occurred
_CHECK = """<script>
window.__errors = 0;
window.addEventListener('error', function () { window.__errors += 1; });
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }
  document.body.setAttribute('data-images-ok', ok + '/' + imgs.length);
  document.body.setAttribute('data-js-errors', String(window.__errors));
});
</script>"""


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode()


def write_report(rep, out_dir) -> Path:
    """Write ``index.html``, ``figures/*.png|svg``, ``data/*`` and ``claims.json`` into ``out_dir``."""
    from epicycle._version import __version__
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "data").mkdir(exist_ok=True)
    for name, ds in rep.data.items():
        ds.to_netcdf(out / "data" / name)
    claims = [c.__dict__ for c in rep.claims]
    (out / "claims.json").write_text(dumps(claims, indent=1))
    (out / "references.json").write_text(dumps([r.to_dict() for r in rep.references], indent=1))
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>epicycle: Fan et al. 2016 reproduced</title>"
             f"<style>{_CSS}</style></head><body>",
             "<h1>Fan et al. (2016), reproduced by epicycle</h1>",
             f"<p>epicycle {html.escape(__version__)}; Lagrangian formulation unless a claim says otherwise"
             + ("; <b>lateral model</b> (fan2016_lateral, housing accelerometer in m/s^2, supports assumed: "
                "docs/model.md section 13)" if getattr(rep, "model", "torsional") == "lateral" else "")
             + (f"; {html.escape(rep.phasing_note)}" if getattr(rep, "phasing_note", "") else "") + ". "
             "Verdicts are computed from this run's numbers. Model, derivation and discussion: docs/model.md and "
             "docs/results.md.</p>", "<h2>Claims</h2><table><tr><th>item</th><th>the paper</th><th>epicycle</th>"
             "<th>verdict</th><th>criterion and why</th></tr>"]
    for c in rep.claims:
        cls = "cannot" if c.verdict.startswith("cannot") else c.verdict
        parts.append(f"<tr><td>{html.escape(c.item)}</td><td>{html.escape(c.paper)}</td><td>{html.escape(c.epicycle)}</td>"
                     f"<td class='{cls}'>{html.escape(c.verdict)}</td><td>{html.escape(c.detail)}</td></tr>")
    parts.append("</table>")
    for title, (header, rows) in rep.tables.items():
        parts.append(f"<h2>{html.escape(title)}</h2><table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r) + "</tr>" for r in rows]
        parts.append("</table>")
    parts.append("<h2>Figures</h2>")
    for name, (caption, fig) in rep.figures.items():
        fig.savefig(out / "figures" / f"{name}.png", dpi=110)
        fig.savefig(out / "figures" / f"{name}.svg")
        parts.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{_png(fig)}'>"
                     f"<figcaption>{html.escape(caption)} (files: figures/{name}.png, .svg)</figcaption></figure>")
    if rep.warnings:
        parts.append("<h2>Model warnings met on the way</h2><ul>" +
                     "".join(f"<li>{html.escape(w)}</li>" for w in rep.warnings) + "</ul>")
    parts.append("<h2>References of the models used</h2><ol>" +
                 "".join(f"<li><b>{html.escape(r.key)}</b> ({html.escape(r.role)}): {html.escape(r.citation)}</li>"
                         for r in rep.references) + "</ol>")
    timing = ", ".join(f"{k}: {v:.1f} s" for k, v in rep.timings.items())
    parts.append(f"<p>Timings: {html.escape(timing)}.</p>{_CHECK}</body></html>")
    path = out / "index.html"
    path.write_text("\n".join(parts))
    return path
