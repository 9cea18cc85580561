"""A run's printed output as text: the MIMIC listing (title cards, constants, each run's
table and line-printer plots) and a CSMP deck's listing. Shared by ``mimic run`` and the
studio; the table and plot pieces are :mod:`mimic.report.table`, :mod:`mimic.report.csmp`
and :mod:`mimic.report.printer`."""

from __future__ import annotations


def listed_constants(model, overrides) -> dict[str, float]:
    """The CON values this invocation uses: the deck's, with single-valued overrides applied."""
    constants = dict(model.constants)
    for name, value in overrides.items():
        if name in constants and not isinstance(value, list):
            constants[name] = value
    return constants


def distinguishing_names(model, overrides) -> list[str]:
    """The names whose values tell the runs apart: PAR names and swept overrides."""
    names = list(model.parameter_names)
    names += [n for n, v in overrides.items() if isinstance(v, list) and n not in names]
    return names


def printed_listing(model, data, table_columns, overrides, printer_plot: bool) -> str:
    """Title cards, program constants, then each run's table (and printer plots)."""
    from mimic.report import table

    shown = distinguishing_names(model, overrides)
    parts = [table.title_block(model.titles, model.path), "", table.constants_listing(listed_constants(model, overrides))]
    for i, run in enumerate(data, start=1):
        parts += ["", table.run_title(i, len(data), run, shown), table.run_table(run, table_columns, model.headings)]
        if not run.ok:
            parts.append(f"*** RUN {i} FAILED: {run.message}")
        if printer_plot:
            parts += ["", *printer_plots(model, run, i, len(data))]
    return "\n".join(parts) + "\n"


def csmp_listing(model, data, overrides) -> str:
    """A CSMP deck's printed output (``mimic.report.csmp``), from its ``Listing``."""
    from mimic.report import csmp

    listing = model.listing
    hidden = {"DT", "DTMAX", "DTMIN", *listing.generated}
    constants = {n: v for n, v in listed_constants(model, overrides).items() if n not in hidden}
    return csmp.listing(model.titles, listing.labels, constants, data, prints=listing.prints, plots=listing.plots,
                        ranges=listing.ranges, prdel=listing.prdel, outdel=listing.outdel,
                        shown=distinguishing_names(model, overrides), method=listing.method)


def printer_plots(model, run, index: int, total: int) -> list[str]:
    """One line-printer plot per PLO statement of ``run``, inside the STP window."""
    from mimic.report.printer import printer_plot

    window = model.plot_window
    plots = []
    for plot in model.plots:
        x_name, *y_names = plot
        rows = range(len(run.t))
        if window is not None:
            w = run.column(window[0])
            rows = [k for k in rows if window[1] <= w[k] <= window[2]]
        x = [run.column(x_name)[k] for k in rows]
        ys = {name: [run.column(name)[k] for k in rows] for name in y_names}
        title = f"PLO({', '.join(plot)})   RUN {index} OF {total}   {run.label}"
        plots.append(printer_plot(x_name, x, ys, title=title) + "\n")
    return plots
