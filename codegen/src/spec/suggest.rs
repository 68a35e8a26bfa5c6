//! "did you mean ...?" for a misspelt name, from the names it could have been.

/// `"; did you mean `best`?"` when one of `candidates` is close to `name` (a Jaro-Winkler
/// similarity of at least 0.8, or the same letters in another case), else empty.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let best = candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(&name.to_lowercase(), &c.to_lowercase()), c))
        .max_by(|a, b| a.0.total_cmp(&b.0));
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
    }
}
