//! Model-file errors: each is reported with file, line, column and what is wrong, and no
//! input makes the pipeline panic.

use biped_codegen::{RobotSpec, SpecError, mechanics};
use biped_model::MODEL_FILES;
use biped_model::three_link::MODEL_FILE as THREE_LINK;
use biped_tests::seeded;
use rand::Rng;

fn load(text: &str) -> Result<(), SpecError> {
    let spec = RobotSpec::parse(text, "robot.toml")?;
    mechanics::derive(&spec)?;
    Ok(())
}

/// Line and column (1-based) of the first occurrence of `needle` in `text`.
fn position(text: &str, needle: &str) -> (usize, usize) {
    let offset = text.find(needle).unwrap_or_else(|| panic!("`{needle}` not in the model"));
    let before = &text[..offset];
    (before.matches('\n').count() + 1, offset - before.rfind('\n').map_or(0, |i| i + 1) + 1)
}

/// Replaces `from` (which must occur) in the three-link model and expects an error at the
/// first occurrence of `at` in the result whose message contains `message`.
fn expect_error(from: &str, to: &str, at: &str, message: &str) {
    assert!(THREE_LINK.source.contains(from), "`{from}` is not in the three-link model");
    let text = THREE_LINK.source.replacen(from, to, 1);
    let error = load(&text).expect_err("the model must be refused");
    assert!(error.message.contains(message), "expected `{message}`, got `{error}`");
    let (line, column) = position(&text, at);
    assert_eq!((error.file.as_str(), error.line, error.column), ("robot.toml", line, column), "wrong place for `{error}`");
    assert!(error.to_string().starts_with(&format!("robot.toml:{line}:{column}: ")), "{error}");
}

#[test]
fn an_unknown_parameter_is_reported_where_it_is_used() {
    expect_error(r#"{ mass = "mt", at = ["0", "-l"] }"#, r#"{ mass = "mt", at = ["0", "-len"] }"#, "len\"", "unknown name `len`");
}

#[test]
fn an_unknown_coordinate_is_reported_where_it_is_used() {
    expect_error(r#"angle = "q1 + q3""#, r#"angle = "q1 + q4""#, "q4", "unknown name `q4`");
}

#[test]
fn an_expression_that_does_not_parse_is_reported() {
    expect_error(r#"angle = "q1 + q2""#, r#"angle = "q1 + q2)""#, ")\"", "cannot parse expression `q1 + q2)`");
    expect_error(r#"angle = "q1 + q2""#, r#"angle = "q1 + *q2""#, "*q2", "only unary minus is allowed");
}

#[test]
fn an_unsupported_function_is_reported() {
    expect_error(r#"angle = "q1 + q2""#, r#"angle = "q1 + tan(q2)""#, "tan(", "unknown function");
}

#[test]
fn an_undefined_parent_body_is_reported() {
    expect_error(
        r#"parent = "stance_leg.hip"
angle = "q1 + q2""#,
        r#"parent = "thigh.hip"
angle = "q1 + q2""#,
        "\"thigh.hip\"",
        "no body is named `thigh`",
    );
}

#[test]
fn an_undefined_parent_point_is_reported() {
    expect_error(
        r#"parent = "stance_leg.hip"
angle = "q1 + q3""#,
        r#"parent = "stance_leg.knee"
angle = "q1 + q3""#,
        "\"stance_leg.knee\"",
        "has no point `knee`",
    );
}

#[test]
fn a_cycle_of_parents_is_reported() {
    expect_error(
        r#"parent = "stance_leg.hip"
angle = "q1 + q2""#,
        r#"parent = "swing_leg.foot"
angle = "q1 + q2""#,
        "\"swing_leg.foot\"",
        "cycle",
    );
}

#[test]
fn a_body_that_no_coordinate_moves_is_reported() {
    let rock =
        "[[bodies]]\nname = \"rock\"\nparent = \"ground\"\nangle = \"0.3\"\nmasses = [{ mass = \"m\", at = [\"1\", \"0\"] }]\n\n[gravity]";
    expect_error("[gravity]", rock, "\"rock\"", "body `rock` is not moved by any coordinate");
}

#[test]
fn a_negative_mass_is_reported() {
    expect_error(r#"{ mass = "mt", at"#, r#"{ mass = "-mt", at"#, "\"-mt\"", "a mass must be positive");
    expect_error("mt = 10.0", "mt = -10.0", "\"mt\"", "is -10 with the default parameters");
}

#[test]
fn a_zero_mass_is_reported() {
    expect_error(r#"{ mass = "mt", at"#, r#"{ mass = "mt - mt", at"#, "\"mt - mt\"", "is 0 with the default parameters");
}

#[test]
fn a_mass_that_depends_on_the_configuration_is_reported() {
    expect_error(r#"{ mass = "mt", at"#, r#"{ mass = "mt * q1", at"#, "\"mt * q1\"", "must not depend on the coordinates");
}

#[test]
fn a_swap_that_does_not_map_the_stance_foot_onto_the_swing_foot_is_reported() {
    // A shorter swing leg: the swapped robot would have its feet in the wrong places.
    expect_error(
        r#"points = { foot = ["0", "-r"] }"#,
        r#"points = { foot = ["0", "-0.9 * r"] }"#,
        "[impact]",
        "does not map the stance foot",
    );
}

#[test]
fn a_swap_of_bodies_that_cannot_be_relabeled_is_reported() {
    expect_error(
        r#"swap = [["stance_leg", "swing_leg"]]"#,
        r#"swap = [["stance_leg", "torso"]]"#,
        "[impact]",
        "does not map the stance foot",
    );
}

#[test]
fn a_misspelt_field_is_reported_by_the_toml_reader() {
    expect_error("masses = [{ mass = \"mt\"", "masss = [{ mass = \"mt\"", "masss", "unknown field `masss`");
}

#[test]
fn a_missing_section_is_reported() {
    let text = THREE_LINK.source.replacen("[contact]", "[kontakt]", 1);
    let error = load(&text).expect_err("refused");
    assert!(error.message.contains("kontakt"), "{error}");
}

#[test]
fn a_coordinate_listed_twice_is_reported() {
    expect_error(r#"coordinates = ["q1", "q2", "q3"]"#, r#"coordinates = ["q1", "q2", "q2"]"#, "\"q2\"]", "listed twice");
}

#[test]
fn a_stance_foot_away_from_the_origin_is_reported() {
    expect_error(r#"stance_foot = "stance_leg.foot""#, r#"stance_foot = "stance_leg.hip""#, "\"stance_leg.hip\"\nswing", "world origin");
}

#[test]
fn a_parameter_that_is_not_an_identifier_is_reported() {
    expect_error("mh = 15.0", "\"m h\" = 15.0", "\"m h\"", "not a valid identifier");
}

/// Small edits that a person might make by mistake.
fn mutate(text: &str, rng: &mut impl Rng) -> String {
    const SNIPPETS: [&str; 24] = [
        "\"",
        "[",
        "]",
        "=",
        ",",
        "-",
        "*",
        "/ 0",
        "q1",
        "nope",
        "pi",
        "sin(",
        ")",
        "\n",
        "0",
        "-1e308",
        "1e999",
        "\"ground\"",
        ".",
        "#",
        "{",
        "}",
        "/ (r - r)",
        "sqrt(-1) *",
    ];
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..=3) {
        let at = rng.random_range(0..=chars.len());
        match rng.random_range(0..4) {
            0 => {
                let end = (at + rng.random_range(1..=12)).min(chars.len());
                chars.drain(at..end);
            }
            1 => {
                let snippet = SNIPPETS[rng.random_range(0..SNIPPETS.len())];
                chars.splice(at..at, snippet.chars());
            }
            2 => {
                let line_start = chars[..at].iter().rposition(|&c| c == '\n').map_or(0, |i| i + 1);
                let line_end = chars[at..].iter().position(|&c| c == '\n').map_or(chars.len(), |i| at + i + 1);
                let line: Vec<char> = chars[line_start..line_end].to_vec();
                chars.splice(line_start..line_start, line);
            }
            _ => {
                if let Some(offset) = chars[at..].iter().position(char::is_ascii_digit) {
                    chars[at + offset] = ['0', '9', '-'][rng.random_range(0..3)];
                }
            }
        }
    }
    chars.into_iter().collect()
}

#[test]
fn thousands_of_mutated_model_files_give_an_error_or_a_model_never_a_panic() {
    let mut rng = seeded("mutations");
    let (mut accepted, mut refused) = (0, 0);
    for i in 0..3000 {
        let file = MODEL_FILES[i % MODEL_FILES.len()];
        let text = mutate(file.source, &mut rng);
        let lines = text.lines().count().max(1);
        match RobotSpec::parse(&text, "mutant.toml").and_then(|spec| mechanics::derive(&spec).map(|m| (spec, m))) {
            Ok((spec, mut mech)) => {
                accepted += 1;
                if accepted % 25 == 0 {
                    let generated = biped_codegen::emit::generate(&spec, &mut mech, "mutant.toml", "regenerate it");
                    assert!(generated.source.contains("pub fn mass_matrix"));
                }
            }
            Err(e) => {
                refused += 1;
                assert!(e.line >= 1 && e.line <= lines + 1 && e.column >= 1, "error outside the file: {e}");
                assert!(!e.message.is_empty());
            }
        }
    }
    assert!(accepted > 100 && refused > 100, "mutations should both pass and fail: {accepted} accepted, {refused} refused");
}

#[test]
fn a_division_by_zero_in_gravity_is_reported_at_the_gravity_section() {
    expect_error("[gravity]\ng = \"g\"", "[gravity]\ng = \"g / (m - m)\"", "\"g / (m - m)\"", "division by zero");
}
