"""HTML report pages: tables and figures in one self-contained folder (index.html beside its PNGs)."""
import html
import math
import pathlib

STYLE = ("body{font-family:sans-serif;max-width:72em;margin:1em auto;padding:0 1em;color:#222}"
         "table{border-collapse:collapse;margin:0.5em 0 1em}td,th{border:1px solid #ccc;padding:2px 6px;"
         "text-align:left}th{background:#f4f4f4}figure{margin:1em 0}img{max-width:100%}"
         "figcaption{font-size:90%;color:#555}.no{color:#b00;font-weight:bold}")


class Page:
    """Builds one HTML page; write() puts it at folder/index.html (figures are files in folder)."""

    def __init__(self, title):
        self.title, self.parts = title, [f"<h1>{html.escape(title)}</h1>"]

    def heading(self, text, level=2):
        self.parts.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def paragraph(self, text):
        self.parts.append(f"<p>{html.escape(text)}</p>")

    def table(self, header, rows, flag=None):
        """rows: sequences of cells (str or numbers); flag(row) -> True marks a row's last cell."""
        cells = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
        body = []
        for row in rows:
            tds = [html.escape(_fmt(c)) for c in row]
            if flag is not None and flag(row):
                tds[-1] = f'<span class="no">{tds[-1]}</span>'
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in tds) + "</tr>")
        self.parts.append(f"<table><tr>{cells}</tr>\n" + "\n".join(body) + "</table>")

    def figure(self, filename, caption):
        name = html.escape(pathlib.Path(filename).name)
        self.parts.append(f'<figure><img src="{name}" alt="{html.escape(caption)}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def write(self, folder):
        folder = pathlib.Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "index.html"
        path.write_text(f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
                        '<link rel="icon" href="data:,">'
                        f"<title>{html.escape(self.title)}</title><style>{STYLE}</style></head><body>\n"
                        + "\n".join(self.parts) + "\n</body></html>\n")
        return path


def _fmt(c):
    if isinstance(c, bool) or c is None:
        return {True: "yes", False: "no", None: ""}[c]
    if isinstance(c, float):
        return "" if math.isnan(c) else f"{c:.4g}"
    return str(c)


def sweep_report(frame, folder, x=None, metrics=("delta1_peak", "delta2_peak", "rise_time", "settling_time"),
                 title="Parameter sweep of the flexible arm"):
    """Writes folder/index.html for a sweep() DataFrame: the plots of `metrics` against the swept
    parameter `x` (default: the first column that varies, other than law and step), the whole
    table, and sweep.csv. Returns the page's path."""
    from . import plot
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    frame.to_csv(folder / "sweep.csv", index=False)
    swept = [c for c in frame.columns if c not in ("law", "step", "status") and c not in _metric_names()
             and frame[c].nunique() > 1]
    x = x or (swept[0] if swept else "step")
    page = Page(title)
    stop = frame.attrs.get("stop")
    page.paragraph(f"{len(frame)} closed-loop runs" + (f" of {stop:g} s each" if stop else "") +
                   f"; {int((frame['status'] == 'ok').sum())} ran to the end, {int(frame['stable'].sum())} stable. "
                   "The table's data are in sweep.csv.")
    fig = plot.plot_sweep(frame, x, list(metrics), hue="law" if "law" in frame else None)
    name = f"sweep_{_slug(x)}.png"
    fig.savefig(folder / name, dpi=plot.DPI)
    import matplotlib.pyplot as plt
    plt.close(fig)
    page.figure(name, f"{', '.join(metrics)} against {x}" + (", one line per law" if "law" in frame else ""))
    page.heading("All runs")
    page.table(list(frame.columns), frame.itertuples(index=False), flag=lambda row: row[-1] != "ok")
    return page.write(folder)


def _metric_names():
    from .metrics import NAMES
    return set(NAMES)


def _slug(name):
    return "".join(ch if ch.isalnum() else "_" for ch in name)
