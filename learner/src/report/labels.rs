//! How the report names levels and snapshot steps, in tables and figures alike.

/// The name a level has in the paper (0/10/50/200 demonstrations = None/Small/Medium/Large).
pub fn level_label(demo_episodes: u64) -> String {
    let paper = match demo_episodes {
        0 => "None",
        10 => "Small",
        50 => "Medium",
        200 => "Large",
        _ => return format!("{demo_episodes} demos"),
    };
    format!("{paper} ({demo_episodes})")
}

/// A step count for axes and titles: `250k`, `1.5M`, `900`.
pub fn step_label(step: u64) -> String {
    match step {
        s if s >= 1_000_000 && s % 100_000 == 0 => format!("{}M", s as f64 / 1e6),
        s if s >= 1_000 && s % 100 == 0 => format!("{}k", s as f64 / 1e3),
        s => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_have_the_papers_names_and_steps_are_short() {
        assert_eq!(level_label(50), "Medium (50)");
        assert_eq!(level_label(3), "3 demos");
        assert_eq!(step_label(250_000), "250k");
        assert_eq!(step_label(1_000_000), "1M");
        assert_eq!(step_label(75), "75");
    }
}
