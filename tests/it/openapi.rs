//! `api/openapi.json` is generated from the code; this test fails when it drifts.
//! Regenerate with `cargo run -- openapi --out api/openapi.json`.

#[test]
fn the_checked_in_openapi_document_matches_the_code() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("api/openapi.json");
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    let generated = lowerbound::openapi_json();
    assert!(
        checked_in == generated,
        "api/openapi.json is out of date: run `cargo run -- openapi --out api/openapi.json`"
    );
    let doc: serde_json::Value = serde_json::from_str(&generated).unwrap();
    for path in [
        "/v1/adversaries",
        "/v1/games",
        "/v1/games/{id}",
        "/v1/games/{id}/moves",
        "/v1/games/{id}/result",
        "/v1/games/{id}/replay",
        "/v1/games/{id}/picture.svg",
        "/v1/games/{id}/ws",
    ] {
        assert!(doc["paths"].get(path).is_some(), "{path} is not documented");
    }
    assert!(doc["info"]["description"].as_str().unwrap().len() > 20);
}
