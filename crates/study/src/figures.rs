//! The paper's figures, drawn with plotters as SVG and PNG (feature `figures`).
//!
//! - `speaking_time_N`, `speaking_time_BS` (Fig. 3): each participant's speaking time in the
//!   moving window, per turn, for one session of each policy;
//! - `communities_N`, `communities_CH` (Fig. 4): the number of Louvain communities per turn;
//! - `boxplot_<metric>`: the session means of each metric, by policy, with the sessions as dots.
//!
//! The example session of a policy is the one whose session mean of the plotted metric is
//! closest to the policy mean (ties: the smallest session id), so the figure shows a
//! typical session and the choice is reproducible.
//!
//! Text needs a TrueType font, loaded at run time (plotters' `ab_glyph` has no system font
//! lookup): `CAIR_FONT` if set, else DejaVu Sans at Debian's path (`fonts-dejavu-core`,
//! installed by `scripts/setup/study.sh`). A missing font is [`StudyError::FontMissing`].

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::StudyError;
use crate::analysis::{Analysis, Metric};
use crate::log::{Policy, SessionLog};

/// The environment variable naming a TrueType font file to use instead of DejaVu Sans.
pub const FONT_ENV: &str = "CAIR_FONT";

/// Where DejaVu Sans is on Debian (fonts-dejavu-core) and a few other distributions.
const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// The family name the charts ask for; the loaded font is registered under it.
const FAMILY: &str = "sans-serif";

/// Tableau's 10 colours: distinct, and dark enough on white (unlike plotters' yellow).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn series_color(i: usize) -> RGBAColor {
    PALETTE[i % PALETTE.len()].to_rgba()
}

/// Pixel size of every figure (SVG and PNG alike).
const SIZE: (u32, u32) = (1000, 600);

/// What [`write_figures`] produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FigureReport {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Figures not drawn, and why.
    pub skipped: Vec<String>,
}

/// Load and register the font once per process.
///
/// # Errors
/// [`StudyError::FontMissing`] listing the paths tried.
pub fn ensure_font() -> Result<(), StudyError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(load_font)
        .clone()
        .map_err(|tried| StudyError::FontMissing { tried })
}

fn load_font() -> Result<(), String> {
    let candidates: Vec<PathBuf> = match std::env::var_os(FONT_ENV) {
        // An explicit choice is not silently replaced by a default.
        Some(path) => vec![PathBuf::from(path)],
        None => FONT_CANDIDATES.iter().map(PathBuf::from).collect(),
    };
    register_first(&candidates)
}

/// Register the first readable font of `candidates`; on failure, say what each gave.
fn register_first(candidates: &[PathBuf]) -> Result<(), String> {
    let mut tried = Vec::new();
    for path in candidates {
        match std::fs::read(path) {
            Ok(bytes) => {
                // plotters keeps fonts for the whole process (it wants &'static); this runs
                // once per process, from ensure_font.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                match plotters::style::register_font(FAMILY, FontStyle::Normal, bytes) {
                    Ok(()) => return Ok(()),
                    Err(_) => {
                        tried.push(format!("{} (not a TrueType/OpenType font)", path.display()))
                    }
                }
            }
            Err(e) => tried.push(format!("{} ({e})", path.display())),
        }
    }
    Err(tried.join(", "))
}

/// Draw every figure of the analysis into `dir` (created if needed).
///
/// # Errors
/// [`StudyError::FontMissing`], [`StudyError::Io`] if `dir` cannot be created, and
/// [`StudyError::Plot`] if drawing or encoding fails.
pub fn write_figures(analysis: &Analysis, dir: &Path) -> Result<FigureReport, StudyError> {
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|source| StudyError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let mut report = FigureReport::default();

    for policy in [Policy::N, Policy::BS] {
        match representative(analysis, policy, Metric::SpeakingTimeError) {
            Some(log) => report.files.extend(speaking_time_figure(
                log,
                &dir.join(format!("speaking_time_{policy}")),
            )?),
            None => report.skipped.push(format!(
                "speaking_time_{policy}: no {policy} session with turns"
            )),
        }
    }
    for policy in [Policy::N, Policy::CH] {
        match representative(analysis, policy, Metric::Communities) {
            Some(log) => report.files.extend(communities_figure(
                log,
                &dir.join(format!("communities_{policy}")),
            )?),
            None => report.skipped.push(format!(
                "communities_{policy}: no {policy} session with turns"
            )),
        }
    }
    for metric in Metric::ALL {
        report.files.extend(boxplot_figure(
            analysis,
            metric,
            &dir.join(format!("boxplot_{}", metric.key())),
        )?);
    }
    Ok(report)
}

/// The session of `policy` whose mean of `metric` is closest to the policy mean.
#[must_use]
pub fn representative(analysis: &Analysis, policy: Policy, metric: Metric) -> Option<&SessionLog> {
    let mean = analysis.policies.get(&policy)?.metric(metric).mean?;
    let best = analysis
        .sessions
        .iter()
        .filter(|s| s.policy == policy)
        .min_by(|a, b| {
            let (da, db) = (
                (a.value(metric) - mean).abs(),
                (b.value(metric) - mean).abs(),
            );
            da.total_cmp(&db)
                .then_with(|| a.session_id.cmp(&b.session_id))
        })?;
    analysis
        .logs
        .iter()
        .find(|l| l.start.session_id == best.session_id)
}

/// Fig. 3 for one session: `stem.svg` and `stem.png`.
///
/// # Errors
/// [`StudyError::FontMissing`] or [`StudyError::Plot`].
pub fn speaking_time_figure(log: &SessionLog, stem: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let participants = log.participants();
    let series: Vec<(String, Vec<(f64, f64)>)> = participants
        .iter()
        .map(|id| {
            let points = log
                .turns
                .iter()
                .filter_map(|t| {
                    let total = t.window_totals.iter().find(|w| &w.profile_id == id)?;
                    Some((t.turn as f64, total.speaking_time))
                })
                .collect();
            (short_name(&log.display_name(id)), points)
        })
        .collect();
    let figure = LinesFigure {
        caption: format!(
            "Speaking time in the moving window: {} session {}",
            log.start.policy, log.start.session_id
        ),
        y_desc: "Speaking time in the window (s)",
        series,
        integer_y: false,
    };
    render(&figure, stem)
}

/// Fig. 4 for one session: `stem.svg` and `stem.png`.
///
/// # Errors
/// [`StudyError::FontMissing`] or [`StudyError::Plot`].
pub fn communities_figure(log: &SessionLog, stem: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let points = log
        .turns
        .iter()
        .map(|t| (t.turn as f64, t.number_of_communities as f64))
        .collect();
    let figure = LinesFigure {
        caption: format!(
            "Number of communities: {} session {}",
            log.start.policy, log.start.session_id
        ),
        y_desc: "Number of communities",
        series: vec![("communities".to_owned(), points)],
        integer_y: true,
    };
    render(&figure, stem)
}

/// Box plot of the session means of `metric` by policy: `stem.svg` and `stem.png`.
///
/// # Errors
/// [`StudyError::FontMissing`] or [`StudyError::Plot`].
pub fn boxplot_figure(
    analysis: &Analysis,
    metric: Metric,
    stem: &Path,
) -> Result<Vec<PathBuf>, StudyError> {
    let groups = analysis
        .policies
        .keys()
        .map(|&p| {
            let values = analysis
                .sessions
                .iter()
                .filter(|s| s.policy == p)
                .map(|s| s.value(metric))
                .collect();
            (p.code().to_owned(), values)
        })
        .collect();
    let figure = BoxFigure {
        caption: format!("{} by policy", metric_title(metric)),
        y_desc: format!("{} (session means)", metric.label()),
        groups,
    };
    render(&figure, stem)
}

fn metric_title(metric: Metric) -> &'static str {
    match metric {
        Metric::SpeakingTimeError => "Speaking time error (s)",
        Metric::WordCountError => "Number of words error",
        Metric::Communities => "Number of communities",
    }
}

/// Shorten a bare profile id (a UUID) so legends stay readable.
fn short_name(name: &str) -> String {
    if name.chars().count() > 16 {
        format!("{}…", name.chars().take(8).collect::<String>())
    } else {
        name.to_owned()
    }
}

/// A chart that can be drawn on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Draw `figure` to `stem.svg` and `stem.png`.
fn render(figure: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, StudyError> {
    ensure_font()?;
    let name = stem.file_name().map_or_else(
        || stem.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let plot_err = |e: &dyn std::fmt::Display| StudyError::Plot {
        figure: name.clone(),
        message: e.to_string(),
    };
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        figure.draw(&root).map_err(|e| plot_err(&e))?;
        root.present().map_err(|e| plot_err(&e))?;
    }
    let (width, height) = SIZE;
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        figure.draw(&root).map_err(|e| plot_err(&e))?;
        root.present().map_err(|e| plot_err(&e))?;
    }
    write_png(&png, SIZE, &rgb).map_err(|e| plot_err(&e))?;
    Ok(vec![svg, png])
}

/// 8-bit RGB pixels, row by row, as a PNG file.
fn write_png(path: &Path, (width, height): (u32, u32), rgb: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    writer
        .write_image_data(rgb)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    writer
        .finish()
        .map_err(|e| format!("{}: {e}", path.display()))
}

struct LinesFigure {
    caption: String,
    y_desc: &'static str,
    series: Vec<(String, Vec<(f64, f64)>)>,
    /// Whole-number ticks on y (counts).
    integer_y: bool,
}

impl Figure for LinesFigure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let all = self.series.iter().flat_map(|(_, p)| p.iter());
        let x_max = all.clone().map(|p| p.0).fold(1.0, f64::max);
        let y_max = all.map(|p| p.1).fold(0.0, f64::max);
        let y_top = if self.integer_y {
            y_max.max(4.0) + 0.5
        } else {
            (y_max * 1.1).max(1.0)
        };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.caption, (FAMILY, 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5..x_max + 0.5, 0.0..y_top)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc("Turn")
            .y_desc(self.y_desc)
            .label_style((FAMILY, 18))
            .axis_desc_style((FAMILY, 20));
        mesh.x_label_formatter(&|x| format!("{x:.0}"));
        if self.integer_y {
            mesh.y_labels(y_top.ceil() as usize + 1)
                .y_label_formatter(&|y| format!("{y:.0}"));
        }
        mesh.draw()?;
        for (i, (name, points)) in self.series.iter().enumerate() {
            let color = series_color(i);
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    color.stroke_width(2),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
            chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        if self.series.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font((FAMILY, 18))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    }
}

struct BoxFigure {
    caption: String,
    y_desc: String,
    groups: Vec<(String, Vec<f64>)>,
}

impl Figure for BoxFigure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let y_max = self
            .groups
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .fold(0.0, f64::max);
        let k = self.groups.len();
        let names: Vec<String> = self.groups.iter().map(|(n, _)| n.clone()).collect();
        // Group i sits at x = i + 1; labels are drawn only at those integers.
        let label = move |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-9 && i >= 1.0 {
                names.get(i as usize - 1).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.caption, (FAMILY, 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.4..k as f64 + 0.6, 0.0..(y_max * 1.1).max(1.0))?;
        chart
            .configure_mesh()
            .x_desc("Policy")
            .y_desc(self.y_desc.as_str())
            .x_labels(4 * k + 3)
            .x_label_formatter(&label)
            .label_style((FAMILY, 18))
            .axis_desc_style((FAMILY, 20))
            .disable_x_mesh()
            .draw()?;
        for (i, (_, values)) in self.groups.iter().enumerate() {
            let Some(b) = BoxStats::of(values) else {
                continue;
            };
            let x = i as f64 + 1.0;
            let color = series_color(i);
            let line = color.stroke_width(2);
            let (half, cap) = (0.18, 0.09);
            chart.draw_series([
                Rectangle::new([(x - half, b.q1), (x + half, b.q3)], line),
                Rectangle::new(
                    [(x - half, b.q1), (x + half, b.q3)],
                    color.mix(0.15).filled(),
                ),
            ])?;
            chart.draw_series([
                PathElement::new(
                    vec![(x - half, b.median), (x + half, b.median)],
                    color.stroke_width(3),
                ),
                PathElement::new(vec![(x, b.q3), (x, b.high)], line),
                PathElement::new(vec![(x, b.q1), (x, b.low)], line),
                PathElement::new(vec![(x - cap, b.high), (x + cap, b.high)], line),
                PathElement::new(vec![(x - cap, b.low), (x + cap, b.low)], line),
            ])?;
            // The sessions themselves, beside the box, so small groups are not misread.
            chart.draw_series(
                values
                    .iter()
                    .map(|&v| Circle::new((x + 0.28, v), 4, color.mix(0.6).filled())),
            )?;
        }
        Ok(())
    }
}

/// Tukey box: quartiles by linear interpolation (numpy's default), whiskers at the most
/// extreme values within 1.5 IQR of the box.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BoxStats {
    low: f64,
    q1: f64,
    median: f64,
    q3: f64,
    high: f64,
}

impl BoxStats {
    fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.to_vec();
        v.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            let pos = q * (v.len() - 1) as f64;
            let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
            v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
        };
        if v.is_empty() {
            return None;
        }
        let (q1, median, q3) = (quantile(0.25), quantile(0.5), quantile(0.75));
        let iqr = q3 - q1;
        let low = v
            .iter()
            .copied()
            .find(|&x| x >= q1 - 1.5 * iqr)
            .unwrap_or(q1);
        let high = v
            .iter()
            .rev()
            .copied()
            .find(|&x| x <= q3 + 1.5 * iqr)
            .unwrap_or(q3);
        Some(Self {
            low,
            q1,
            median,
            q3,
            high,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_stats_follow_tukey() {
        let b = BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
        // 100 is beyond q3 + 1.5 IQR = 7: the whisker stops at 4.
        assert_eq!((b.low, b.high), (1.0, 4.0));
        let one = BoxStats::of(&[5.0]).unwrap();
        assert_eq!(
            (one.low, one.q1, one.median, one.q3, one.high),
            (5.0, 5.0, 5.0, 5.0, 5.0)
        );
        assert_eq!(BoxStats::of(&[]), None);
        let b = BoxStats::of(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (1.75, 2.5, 3.25));
    }

    #[test]
    fn a_missing_or_invalid_font_is_reported_with_each_path() {
        let dir = tempfile::tempdir().unwrap();
        let garbage = dir.path().join("garbage.ttf");
        std::fs::write(&garbage, b"definitely not a font").unwrap();
        let missing = dir.path().join("missing.ttf");
        let err = register_first(&[missing.clone(), garbage.clone()]).unwrap_err();
        assert!(err.contains(&format!("{} (", missing.display())), "{err}");
        assert!(
            err.contains(&format!(
                "{} (not a TrueType/OpenType font)",
                garbage.display()
            )),
            "{err}"
        );
        let shown = StudyError::FontMissing { tried: err }.to_string();
        assert!(
            shown.contains("fonts-dejavu-core") && shown.contains(FONT_ENV),
            "{shown}"
        );
        assert_eq!(register_first(&[]), Err(String::new()));
    }

    #[test]
    fn short_names() {
        assert_eq!(short_name("Anna"), "Anna");
        assert_eq!(
            short_name("0b7e52b4-0c53-4b5e-9d4c-2f1a7a5f3c11"),
            "0b7e52b4…"
        );
    }
}
