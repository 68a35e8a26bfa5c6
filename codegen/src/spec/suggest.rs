//! "did you mean ...?" for a misspelt name, from the names it could have been.

/// `"; did you mean `best`?"` when one of `candidates` is close to `name` (a Jaro-Winkler
/// similarity of at least 0.8, or one edit away, ignoring case), else empty.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let similarity = |c: &str| {
        let (a, b) = (name.to_lowercase(), c.to_lowercase());
        let one_edit = if strsim::levenshtein(&a, &b) <= 1 { 0.9 } else { 0.0 };
        strsim::jaro_winkler(&a, &b).max(one_edit)
    };
    let best = candidates.into_iter().map(|c| (similarity(c), c)).max_by(|a, b| a.0.total_cmp(&b.0));
    match best {
        Some((score, candidate)) if score >= 0.8 && candidate != name => format!("; did you mean `{candidate}`?"),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::did_you_mean;

    #[test]
    fn suggests_the_nearest_name_only_when_it_is_near() {
        let names = ["stance_shank", "stance_thigh", "swing_shank"];
        assert_eq!(did_you_mean("stance_shnk", names), "; did you mean `stance_shank`?");
        assert_eq!(did_you_mean("Swing_Shank", names), "; did you mean `swing_shank`?");
        assert_eq!(did_you_mean("torso", names), "");
        assert_eq!(did_you_mean("x", []), "");
        assert_eq!(did_you_mean("q_1", ["q1", "q2", "dq1"]), "; did you mean `q1`?");
    }
}
