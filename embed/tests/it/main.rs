//! Integration tests of what the doors share: opening models, the checked
//! evaluations, and the launch with its rows.

mod eval;
mod launch;
mod spec;

/// `to_json` of a run without the line of its wall time (the only number
/// of the report that differs between two runs of the same launch).
pub fn json_without_wall_time(run: &launcher::scenario::Run) -> String {
    launcher::scenario::report::to_json(run)
        .lines()
        .filter(|l| !l.contains("\"wall_time_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}
