//! The web app over real HTTP on 127.0.0.1 (a free port per server, each stopped when its test
//! ends): the API's answers against the library's, bad input, the `Host` check, bounded work,
//! a fuzz of the API, the page in headless Chromium, and a load test (`--ignored`).

mod api;
mod browser;

mod fuzz;
mod load;
mod robustness;
mod security;
mod support;
mod work;
