//! `dcm_walking`: command-line tool (offline planning, gain analysis, demo walk).

fn main() {}
