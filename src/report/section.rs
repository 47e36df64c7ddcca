//! Report sections as data: each section function computes its HTML blocks and the files it
//! contributes ([`OutFile`]: name, bytes, and what the README says about it) without touching
//! the disk; [`write_files`] writes them and the directory's generated `README.txt`.
//!
//! A new section of the design report is one function returning a [`SectionOutput`] and one
//! call line in `design_report::sections` (see `transient_section.rs`,
//! `calibration_section.rs`).

use super::data::{versioned_json, Column, Index, Table};
use super::html::Block;
use super::plot::{Figure, LinePlot};
use super::{write_atomic, ReportError};
use std::path::{Path, PathBuf};

/// One file of an output directory, not yet written.
#[derive(Debug, Clone)]
pub struct OutFile {
    /// Path relative to the output directory, `/`-separated (e.g. `plots/field.png`).
    pub name: String,
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// One line for the README.
    pub about: String,
    /// Columns of a CSV file, for the README (empty otherwise).
    pub columns: Vec<Column>,
}

/// A plot to write as PNG + SVG and to embed.
pub enum Plot {
    /// Line plots: small SVGs, embedded inline (crisp at any zoom).
    Line(LinePlot),
    /// A figure of stacked panels, embedded inline like a line plot.
    Fig(Figure),
    /// A picture drawn elsewhere with thousands of triangles: its SVG is megabytes, so the
    /// report embeds the PNG and links the SVG file.
    Raster {
        /// The SVG document.
        svg: String,
        /// The PNG file's bytes.
        png: Vec<u8>,
    },
}

/// A section's heading, HTML blocks and files.
#[derive(Debug, Clone, Default)]
pub struct SectionOutput {
    /// Heading of the section in the report.
    pub heading: String,
    /// The section's HTML blocks, in order.
    pub blocks: Vec<Block>,
    /// The files the section writes into the output directory.
    pub files: Vec<OutFile>,
}

impl SectionOutput {
    /// An empty section headed `heading`.
    pub fn new(heading: &str) -> SectionOutput {
        SectionOutput {
            heading: heading.into(),
            ..Default::default()
        }
    }

    /// Appends an HTML block.
    pub fn block(&mut self, b: Block) {
        self.blocks.push(b);
    }

    /// Adds a file.
    pub fn file(&mut self, name: &str, bytes: Vec<u8>, about: &str) {
        self.files.push(OutFile {
            name: name.into(),
            bytes,
            about: about.into(),
            columns: Vec::new(),
        });
    }

    /// Adds a CSV table (its columns go into the README).
    pub fn table(&mut self, name: &str, table: &Table) -> Result<(), ReportError> {
        self.files.push(OutFile {
            name: name.into(),
            bytes: table.to_csv()?,
            about: table.about.clone(),
            columns: table.columns.clone(),
        });
        Ok(())
    }

    /// Adds a JSON document with a `format_version`.
    pub fn json<T: serde::Serialize>(
        &mut self,
        name: &str,
        about: &str,
        value: &T,
    ) -> Result<(), ReportError> {
        let text = versioned_json(value)?;
        self.file(name, text.into_bytes(), about);
        Ok(())
    }

    /// Adds `plots/<stem>.svg` and `.png` and the figure block.
    pub fn plot(&mut self, stem: &str, plot: &Plot, caption: &str) -> Result<(), ReportError> {
        let (svg_name, png_name) = (format!("plots/{stem}.svg"), format!("plots/{stem}.png"));
        let (svg, png, raster) = match plot {
            Plot::Line(p) => (p.to_svg()?, p.to_png()?, false),
            Plot::Fig(f) => (f.to_svg()?, f.to_png()?, false),
            Plot::Raster { svg, png } => (svg.clone(), png.clone(), true),
        };
        self.block(if raster {
            Block::Image {
                png: png.clone(),
                caption: caption.to_string(),
                vector: Some(svg_name.clone()),
            }
        } else {
            Block::Figure {
                svg: svg.clone(),
                caption: caption.to_string(),
            }
        });
        self.file(&svg_name, svg.into_bytes(), &format!("{caption} (SVG)"));
        self.file(&png_name, png, &format!("{caption} (PNG)"));
        Ok(())
    }

    /// Adds `<stem>.svg` and `<stem>.png` of a line plot (no figure block), described as
    /// `about (SVG)` and `about (PNG)`.
    pub fn line_plot_files(
        &mut self,
        stem: &str,
        plot: &LinePlot,
        about: &str,
    ) -> Result<(), ReportError> {
        self.file(
            &format!("{stem}.svg"),
            plot.to_svg()?.into_bytes(),
            &format!("{about} (SVG)"),
        );
        self.file(
            &format!("{stem}.png"),
            plot.to_png()?,
            &format!("{about} (PNG)"),
        );
        Ok(())
    }

    /// Moves the files of `other` under `prefix/` into this section (its blocks are dropped).
    pub fn take_files(&mut self, prefix: &str, files: Vec<OutFile>) {
        for mut f in files {
            f.name = format!("{prefix}/{}", f.name);
            self.files.push(f);
        }
    }
}

/// Writes `files` into `dir` (each atomically) and a `README.txt` titled `title` listing them
/// (and itself); returns the paths written.
pub fn write_files(
    dir: &Path,
    title: &str,
    files: &[OutFile],
) -> Result<Vec<PathBuf>, ReportError> {
    let mut index = Index::new(title);
    let mut out = Vec::with_capacity(files.len() + 1);
    for f in files {
        let p = dir.join(&f.name);
        write_atomic(&p, &f.bytes)?;
        index.add(&f.name, &f.about, f.columns.clone());
        out.push(p);
    }
    index.add(
        "README.txt",
        "this index (generated: every file of the directory, its columns and units)",
        vec![],
    );
    index.add(
        crate::report::outdir::MANIFEST,
        "the files stiffact wrote here, one per line: a later run with --force replaces only these",
        vec![],
    );
    let p = dir.join("README.txt");
    write_atomic(&p, index.render().as_bytes())?;
    out.push(p);
    Ok(out)
}
