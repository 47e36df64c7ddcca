//! Pareto front outputs (`stiffact optimize --pareto`), from the front's record only: the table
//! (`pareto.csv`), the record (`pareto.json`), the plot of A against B (`pareto.svg`,
//! `pareto.png`) and the terminal text.

use super::data::{col, Cell, Column, Table};
use super::plot::{LinePlot, Series};
use super::section::{write_files, OutFile, SectionOutput};
use super::ReportError;
use crate::design::chain::Quantity;
use crate::design::pareto::{Goal, PointDetail, Status};
use crate::design::pareto_record::{FrontRecord, FrontVariable};
use crate::format::readable_opt;
use std::path::Path;

/// The CSV column of a quantity: its report.json key, `_ratio` added to a quantity without a
/// unit (`stick_margin_ratio`), so every column carries its unit.
pub fn quantity_column(q: Quantity) -> String {
    let key = q.key();
    if q.unit() == "-" && !key.ends_with("_ratio") {
        format!("{key}_ratio")
    } else {
        key.to_string()
    }
}

/// The CSV column of a variable: its first path with the unit as suffix when the path does not
/// end in it (`region.coil.rect.3_mm`; `spring.thickness_mm` as is).
pub fn variable_column(v: &FrontVariable) -> String {
    let p = &v.paths[0];
    let suffix = v.unit.to_lowercase();
    let has_suffix = ["mm", "um", "nm", "hz", "a", "v", "n"].contains(&suffix.as_str());
    if has_suffix && !p.ends_with(&format!("_{suffix}")) {
        format!("{p}_{suffix}")
    } else {
        p.clone()
    }
}

fn goal_words(g: Goal) -> String {
    format!(
        "{}, {}",
        g.quantity.key(),
        if g.maximize { "maximised" } else { "minimised" }
    )
}

/// pareto.csv: one row per point of the front, k order.
pub fn pareto_table(r: &FrontRecord<PointDetail>) -> Table {
    let (a, b) = (r.front.a, r.front.b);
    let bq = quantity_column(b.quantity);
    let mut cols: Vec<Column> = vec![
        col(
            "point",
            "",
            "index k: 0 the anchor of A, N-1 the anchor of B",
        ),
        col("role", "", "anchor_a, epsilon or anchor_b"),
        col(
            &format!("level_{bq}"),
            b.quantity.unit(),
            "the level B is no worse than (empty for an anchor)",
        ),
        col(
            &quantity_column(a.quantity),
            a.quantity.unit(),
            &format!("A ({}) at the point", goal_words(a)),
        ),
        col(
            &bq,
            b.quantity.unit(),
            &format!("B ({}) at the point", goal_words(b)),
        ),
    ];
    for v in &r.request.variables {
        cols.push(col(
            &variable_column(v),
            &v.unit,
            &format!("variable {} at the point", v.paths.join(" = ")),
        ));
    }
    cols.extend([
        col("status", "", "feasible, infeasible or failed"),
        col("evaluations", "", "model evaluations of the point's run"),
        col(
            "start_from",
            "",
            "the point the run started from (empty: the file's values)",
        ),
        col(
            "dominated_by",
            "",
            "a feasible point better in A and B (empty: none)",
        ),
        col("message", "", "how the run ended, or its error"),
    ]);
    let mut t = Table::new("Pareto front: one row per point", cols);
    let opt = |v: Option<f64>| v.map_or(Cell::Empty, Cell::Num);
    let idx = |v: Option<usize>| v.map_or(Cell::Empty, |k| Cell::Int(k as i64));
    for p in &r.front.points {
        let mut row = vec![
            Cell::Int(p.k as i64),
            p.role.clone().into(),
            opt(p.level),
            opt(p.a),
            opt(p.b),
        ];
        for i in 0..r.request.variables.len() {
            row.push(opt(p.x.as_ref().and_then(|x| x.get(i).copied())));
        }
        row.extend([
            p.status.word().into(),
            Cell::Int(p.evaluations as i64),
            idx(p.start_from),
            idx(p.dominated_by),
            p.message.clone().into(),
        ]);
        t.row(row);
    }
    t
}

fn axis(g: Goal) -> String {
    format!(
        "{} ({}), {}",
        g.quantity.key(),
        g.quantity.unit(),
        if g.maximize { "maximised" } else { "minimised" }
    )
}

/// The plot: B across, A up; the feasible points joined in k order, the anchors, the
/// infeasible ends and the dominated points marked.
pub fn pareto_plot(r: &FrontRecord<PointDetail>) -> LinePlot {
    let f = &r.front;
    let mut plot = LinePlot::new(
        format!(
            "Pareto front: {} against {}",
            f.a.quantity.key(),
            f.b.quantity.key()
        ),
        axis(f.b),
        axis(f.a),
    );
    let sel = |keep: &dyn Fn(&crate::design::pareto::FrontPoint<PointDetail>) -> bool| {
        let pts: Vec<(f64, f64)> = f
            .points
            .iter()
            .filter(|p| keep(p))
            .filter_map(|p| Some((p.b?, p.a?)))
            .collect();
        (
            pts.iter().map(|p| p.0).collect::<Vec<f64>>(),
            pts.iter().map(|p| p.1).collect::<Vec<f64>>(),
        )
    };
    let front = |p: &crate::design::pareto::FrontPoint<PointDetail>| {
        p.status == Status::Feasible && p.dominated_by.is_none()
    };
    let (x, y) = sel(&front);
    if !x.is_empty() {
        plot = plot.with_series(Series::new("front (feasible points)", x, y));
    }
    let (x, y) = sel(&|p| front(p) && p.role == "epsilon");
    if !x.is_empty() {
        plot = plot.with_series(Series::points("epsilon-constraint optima", x, y));
    }
    let (x, y) = sel(&|p| front(p) && p.role != "epsilon");
    if !x.is_empty() {
        plot = plot.with_series(Series::points("anchors (best A, best B)", x, y));
    }
    let (x, y) = sel(&|p| p.status == Status::Infeasible);
    if !x.is_empty() {
        plot = plot.with_series(Series::points("infeasible end of a run", x, y));
    }
    let (x, y) = sel(&|p| p.status == Status::Feasible && p.dominated_by.is_some());
    if !x.is_empty() {
        plot = plot.with_series(Series::points("dominated (a local optimum)", x, y));
    }
    plot
}

/// Writes pareto.csv, pareto.json, pareto.svg, pareto.png, the points' files (`extra`, e.g.
/// `points/point-2.toml`) and README.txt into `dir`.
pub fn write_pareto(
    dir: &Path,
    r: &FrontRecord<PointDetail>,
    extra: Vec<OutFile>,
) -> Result<(), ReportError> {
    let mut out = SectionOutput::new("Pareto front");
    out.table("pareto.csv", &pareto_table(r))?;
    out.json(
        "pareto.json",
        "the front: input file hash, points, shard (if one), the request (variables, \
         constraints, settings), the anchors, the levels and every point (level, status, \
         variables, A, B, every quantity on its run's last mesh, constraints, active \
         constraints with multipliers)",
        r,
    )?;
    let plot = pareto_plot(r);
    if !plot.series.is_empty() {
        out.line_plot_files("pareto", &plot, &plot.title)?;
    }
    out.files.extend(extra);
    write_files(
        dir,
        &format!(
            "stiffact optimize --pareto: {} against {}",
            goal_words(r.front.a),
            goal_words(r.front.b)
        ),
        &out.files,
    )?;
    Ok(())
}

/// The terminal table of a front.
pub fn pareto_text(r: &FrontRecord<PointDetail>) -> String {
    let f = &r.front;
    let (a, b) = (f.a, f.b);
    let mut s = format!(
        "Pareto front: A = {} ({}), B = {} ({}), {} points{}\n",
        goal_words(a),
        a.quantity.unit(),
        goal_words(b),
        b.quantity.unit(),
        f.n,
        r.header.shard.map_or(String::new(), |s| format!(
            ", shard {}/{}",
            s.index, s.count
        ))
    );
    s.push_str(&format!(
        "  {:>5} {:<9} {:>12} {:>12} {:>12} {:<10} {:>6} {:>5}\n",
        "point", "role", "level", "A", "B", "status", "evals", "from"
    ));
    for p in &f.points {
        s.push_str(&format!(
            "  {:>5} {:<9} {:>12} {:>12} {:>12} {:<10} {:>6} {:>5}{}\n",
            p.k,
            p.role,
            readable_opt(p.level),
            readable_opt(p.a),
            readable_opt(p.b),
            p.status.word(),
            p.evaluations,
            p.start_from.map_or("file".into(), |k| k.to_string()),
            p.dominated_by
                .map_or(String::new(), |k| format!("  dominated by point {k}"))
        ));
        if p.status != Status::Feasible {
            s.push_str(&format!("        {}\n", p.message));
        }
    }
    s
}
