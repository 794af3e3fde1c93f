//! The integration tests, as one test binary: every module is a group of tests (select one
//! with `cargo test --test it MODULE::`), and the library and its dependency tree are linked
//! once for all of them rather than once per group.
//!
//! The tests of all groups share one process. None of them may change the process's
//! environment, current directory or global tracing subscriber in place; a test that needs
//! the process to itself runs in a child copy of this binary ([`common::alone`]).

mod common;

mod adversary_props;
mod api;
mod bridge;
mod browser;
mod cellexplore;
mod cli;
mod contract;
mod corridor;
mod crash;
mod ending;
mod faults;
mod fuzz;
mod house;
mod hunts;
mod instances;
mod limits;
mod line_http;
mod openapi;
mod ops;
mod picture;
mod purity;
mod python_client;
mod search;
mod simple;
mod store;
mod tls;
mod tokens;
mod tournament;
mod ws;
