//! The live terminal view (ratatui): link health on top, the latest bursts (newest
//! first; warned bursts highlighted), the latest `STATUSTEXT`s, and a footer.

use std::time::{Duration, Instant};

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table};

use super::state::GroundState;

/// A heartbeat older than this marks the link stale.
pub const HEARTBEAT_STALE: Duration = Duration::from_secs(3);

/// What the view shows besides the state.
#[derive(Debug, Clone)]
pub struct ViewInfo {
    /// The link, in words.
    pub link: String,
    /// The CSV path, if any.
    pub csv: Option<String>,
}

fn num(v: Option<f32>, digits: usize) -> String {
    match v {
        None => "lost".into(),
        Some(v) if v.is_nan() => "-".into(),
        Some(v) => format!("{v:.digits$}"),
    }
}

fn age(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 60.0 {
        format!("{s:.0} s")
    } else if s < 3600.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The health line's text.
pub fn health_line(st: &GroundState, now: Instant) -> (String, bool) {
    let hb = st.last_heartbeat.map(|t| now.duration_since(t));
    let ok = st.link_up && hb.is_some_and(|d| d < HEARTBEAT_STALE);
    let link = if st.link_up { "UP" } else { "DOWN" };
    let hb_text = match hb {
        Some(d) => format!("heartbeat {:.1} s ago", d.as_secs_f64()),
        None => "no heartbeat yet".into(),
    };
    let mut s = format!(
        "link {link} | {hb_text} | {} msgs, {} lost ({:.1}%) | {} drops",
        st.received,
        st.lost,
        st.loss_fraction() * 100.0,
        st.link_drops
    );
    if let (false, Some(e)) = (st.link_up, &st.link_error) {
        s.push_str(&format!(" | {e}"));
    }
    (s, ok)
}

/// Draws the whole view.
pub fn draw(f: &mut Frame<'_>, st: &GroundState, info: &ViewInfo) {
    let now = Instant::now();
    let [top, table, warns, foot] = Layout::vertical([
        Constraint::Length(3),
        Constraint::Min(6),
        Constraint::Length(7),
        Constraint::Length(1),
    ])
    .areas(f.area());
    let (health, ok) = health_line(st, now);
    let hstyle = if ok {
        Style::default().fg(Color::Green)
    } else {
        Style::default().fg(Color::Red).add_modifier(Modifier::BOLD)
    };
    f.render_widget(
        Paragraph::new(Line::from(Span::styled(health, hstyle))).block(
            Block::default()
                .borders(Borders::ALL)
                .title(format!(" irfront-ground: {} ", info.link)),
        ),
        top,
    );
    let header = Row::new([
        "burst",
        "x/c",
        "± unc",
        "CNR",
        "wedges",
        "span lost",
        "age",
        "warning",
    ])
    .style(Style::default().add_modifier(Modifier::BOLD));
    let rows: Vec<Row> = st
        .bursts
        .iter()
        .rev()
        .map(|b| {
            let r = &b.row;
            let warn = b.warnings.join("; ");
            let style = if warn.is_empty() {
                Style::default()
            } else {
                Style::default()
                    .fg(Color::Yellow)
                    .add_modifier(Modifier::BOLD)
            };
            Row::new([
                r.burst.to_string(),
                format!("{:.4}", r.dominant_xc),
                num(r.uncertainty_xc, 4),
                num(r.cnr, 1),
                num(r.wedges, 0),
                num(r.span_lost, 2),
                age(now.duration_since(b.at)),
                warn,
            ])
            .style(style)
        })
        .collect();
    let widths = [
        Constraint::Length(6),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(6),
        Constraint::Length(7),
        Constraint::Length(10),
        Constraint::Length(7),
        Constraint::Min(10),
    ];
    f.render_widget(
        Table::new(rows, widths).header(header).block(
            Block::default().borders(Borders::ALL).title(format!(
                " bursts: {} received ({} late), {} incomplete (lost on the link), {} missing, {} given up ",
                st.bursts_total,
                st.resend.recovered,
                st.groups.incomplete,
                st.resend.missing(),
                st.resend.given_up
            )),
        ),
        table,
    );
    let lines: Vec<Line> = st
        .warnings
        .iter()
        .rev()
        .take(5)
        .map(|w| {
            let style = if w.severity <= 4 {
                Style::default().fg(Color::Yellow)
            } else {
                Style::default()
            };
            Line::from(Span::styled(
                format!("{:>6} ago  {}", age(now.duration_since(w.at)), w.text),
                style,
            ))
        })
        .collect();
    f.render_widget(
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(" messages ")),
        warns,
    );
    let csv = info
        .csv
        .as_deref()
        .map(|p| format!("CSV {p}"))
        .unwrap_or_else(|| "no CSV (--csv OUT.csv)".into());
    f.render_widget(Paragraph::new(format!(" q: quit | {csv}")), foot);
}
