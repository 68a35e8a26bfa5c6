//! Generates this crate's robot from its model file, as a user's crate would.

fn main() {
    println!("cargo::rerun-if-changed=my_biped.toml");
    let text = std::fs::read_to_string("my_biped.toml").expect("the model file is readable");
    let code = match biped_codegen::generate_from_source(&text, "my_biped.toml") {
        Ok(code) => code,
        Err(e) => panic!("{e}"),
    };
    let out = std::path::Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("my_biped.rs");
    std::fs::write(out, code.source).expect("OUT_DIR is writable");
}
