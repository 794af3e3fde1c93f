//! The OpenAPI document against what the server really answers: every route is called as a
//! client would (grid, line and rays games; finished, truncated, an illegal move, errors; the
//! tournament routes), and each answer's status must be one the document lists for the
//! operation and its body must validate against the document's schema for that status and
//! media type, with an independent JSON Schema validator (the `jsonschema` crate). A schema
//! that drifts from the server fails here.

use crate::common::TestApp;
use reqwest::Method;
use serde_json::{Value, json};

/// The document and the validator of one of its answers.
struct Contract {
    doc: Value,
    checked: std::cell::Cell<usize>,
}

/// One reference token of a JSON pointer in a URI fragment: the pointer's escapes, and the
/// braces of a path template percent-encoded.
fn escape(token: &str) -> String {
    token
        .replace('~', "~0")
        .replace('/', "~1")
        .replace('{', "%7B")
        .replace('}', "%7D")
}

impl Contract {
    fn new() -> Contract {
        Contract {
            doc: serde_json::from_str(&lowerbound::openapi_json()).expect("the document is JSON"),
            checked: std::cell::Cell::new(0),
        }
    }

    /// Asserts that `status` is documented for `method template` and that `body` (already
    /// decoded: JSON, or the text of another media type) validates against its schema.
    fn check(&self, method: &str, template: &str, status: u16, ctype: &str, body: &Value) {
        let op = &self.doc["paths"][template][method.to_lowercase()];
        assert!(op.is_object(), "{method} {template} is not documented");
        let response = &op["responses"][status.to_string()];
        assert!(
            response.is_object(),
            "{method} {template} answered {status}, which the document does not list: {body}"
        );
        let media = ctype.split(';').next().unwrap_or_default().trim();
        assert!(
            response["content"].get(media).is_some(),
            "{method} {template} {status} came as {media:?}, which the document does not list \
             (it lists {:?})",
            response["content"]
                .as_object()
                .map(|c| c.keys().collect::<Vec<_>>())
        );
        let pointer = format!(
            "#/paths/{}/{}/responses/{status}/content/{}/schema",
            escape(template),
            method.to_lowercase(),
            escape(media)
        );
        // The whole document is the schema's root, so that its `#/components/...` references
        // resolve; the OpenAPI keywords beside `$ref` mean nothing to a validator.
        let mut schema = self.doc.clone();
        schema["$ref"] = json!(pointer);
        let validator = jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&schema)
            .unwrap_or_else(|e| panic!("the schema at {pointer} does not compile: {e}"));
        let errors: Vec<String> = validator
            .iter_errors(body)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(
            errors.is_empty(),
            "{method} {template} {status}: the body does not validate against {pointer}:\n{}\n\
             body: {body}",
            errors.join("\n")
        );
        self.checked.set(self.checked.get() + 1);
    }
}

/// Calls the server and checks the answer against the document.
async fn call(
    app: &TestApp,
    contract: &Contract,
    method: Method,
    template: &str,
    path: &str,
    body: Option<Value>,
    token: Option<&str>,
) -> (u16, Value) {
    let (status, ctype, json) = app.call(method.clone(), path, body, token).await;
    contract.check(method.as_str(), template, status, &ctype, &json);
    (status, json)
}

/// Creates a game with `body` and checks the answer against the document.
async fn create_game(app: &TestApp, contract: &Contract, body: Value) -> (u16, Value) {
    call(
        app,
        contract,
        Method::POST,
        "/v1/games",
        "/v1/games",
        Some(body),
        None,
    )
    .await
}

/// Sends a move request to the game at `path` and checks the answer against the document.
async fn send_moves(
    app: &TestApp,
    contract: &Contract,
    path: &str,
    body: Option<Value>,
    token: Option<&str>,
) -> (u16, Value) {
    call(
        app,
        contract,
        Method::POST,
        "/v1/games/{id}/moves",
        path,
        body,
        token,
    )
    .await
}

/// A 2 x 2 map: the robot starts at its top-left cell; `ESWN` explores it and comes back.
fn square() -> Value {
    json!({"adversary": "grid/map@1", "params": {"rows": ["S.", ".."]}})
}

#[tokio::test]
async fn every_answer_of_a_grid_game_is_what_the_document_says() {
    let app = TestApp::start().await;
    let c = Contract::new();
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/adversaries",
        "/v1/adversaries",
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);

    let (st, game) = create_game(&app, &c, square()).await;
    assert_eq!(st, 201);
    let id = game["id"].as_str().unwrap().to_string();
    let token = game["token"].as_str().unwrap().to_string();
    let moves = format!("/v1/games/{id}/moves");
    let t = Some(token.as_str());
    // North of the start is off the map: refused, nothing applied.
    let (st, body) = send_moves(&app, &c, &moves, Some(json!({"seq": 0, "moves": "N"})), t).await;
    assert_eq!((st, body["reason"].as_str()), (422, Some("blocked")));
    let (st, _) = send_moves(&app, &c, &moves, Some(json!({"seq": 0, "moves": "E"})), t).await;
    assert_eq!(st, 200);
    let (st, _) = send_moves(&app, &c, &moves, Some(json!({"seq": 5, "moves": "S"})), t).await;
    assert_eq!(st, 409);
    let (st, _) = send_moves(
        &app,
        &c,
        &moves,
        Some(json!({"seq": 1, "moves": "S"})),
        Some("wrong"),
    )
    .await;
    assert_eq!(st, 401);
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}",
        &format!("/v1/games/{id}"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}/result",
        &format!("/v1/games/{id}/result"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 409);
    // The rest of the tour, and one move beyond its end: the end stands, the extra is refused.
    let (st, body) = send_moves(
        &app,
        &c,
        &moves,
        Some(json!({"seq": 1, "moves": "SWNE"})),
        t,
    )
    .await;
    assert_eq!(
        (st, body["reason"].as_str(), body["game_status"].as_str()),
        (422, Some("game_over"), Some("finished"))
    );
    assert_eq!(body["result"]["ratio"]["num"], 1, "{body}");
    let (st, _) = send_moves(&app, &c, &moves, Some(json!({"seq": 2, "moves": "E"})), t).await;
    assert_eq!(st, 410);
    let (st, result) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}/result",
        &format!("/v1/games/{id}/result"),
        None,
        None,
    )
    .await;
    assert_eq!((st, result["opt"]["exact"].as_bool()), (200, Some(true)));
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}",
        &format!("/v1/games/{id}"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let (st, svg) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}/picture.svg",
        &format!("/v1/games/{id}/picture.svg"),
        None,
        None,
    )
    .await;
    assert!(
        st == 200 && svg.as_str().is_some_and(|s| s.contains("<svg")),
        "{svg}"
    );

    // The replay: NDJSON whose every line is a ReplayLine.
    let replay = app
        .http
        .get(format!("{}/v1/games/{id}/replay", app.url))
        .send()
        .await
        .unwrap();
    let ctype = replay.headers()["content-type"]
        .to_str()
        .unwrap()
        .to_string();
    let text = replay.text().await.unwrap();
    c.check("GET", "/v1/games/{id}/replay", 200, &ctype, &json!(text));
    let line_schema = {
        let mut s = c.doc.clone();
        s["$ref"] = json!("#/components/schemas/ReplayLine");
        jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&s)
            .unwrap()
    };
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines.len(),
        1 + 2 + 1,
        "header, two requests, result: {text}"
    );
    for line in &lines {
        let errors: Vec<String> = line_schema
            .iter_errors(line)
            .map(|e| e.to_string())
            .collect();
        assert!(errors.is_empty(), "replay line {line}: {errors:?}");
    }

    // The PNG is bytes of the documented media type.
    let png = app
        .http
        .get(format!("{}/v1/games/{id}/picture.png", app.url))
        .send()
        .await
        .unwrap();
    assert_eq!(png.status(), 200);
    let op = &c.doc["paths"]["/v1/games/{id}/picture.png"]["get"]["responses"]["200"]["content"];
    assert!(
        op.get(png.headers()["content-type"].to_str().unwrap())
            .is_some(),
        "{op}"
    );

    // A truncated game: no ratio, a certified polygon.
    let body = json!({"adversary": "grid/corridor-2@1", "params": {"q": 3}, "max_steps": 1});
    let (_, game) = create_game(&app, &c, body).await;
    let path = format!("/v1/games/{}/moves", game["id"].as_str().unwrap());
    let (st, reply) = send_moves(
        &app,
        &c,
        &path,
        Some(json!({"seq": 0, "moves": "E"})),
        game["token"].as_str(),
    )
    .await;
    assert_eq!(
        (st, reply["status"].as_str()),
        (200, Some("truncated")),
        "{reply}"
    );
    assert!(reply["result"]["ratio"].is_null(), "{reply}");

    // The caller's running games, and a resignation.
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games",
        "/v1/games?status=running",
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let (_, running) = create_game(&app, &c, square()).await;
    let resign = format!("/v1/games/{}/resign", running["id"].as_str().unwrap());
    let (st, _) = call(
        &app,
        &c,
        Method::POST,
        "/v1/games/{id}/resign",
        &resign,
        None,
        Some("wrong"),
    )
    .await;
    assert_eq!(st, 401);
    let (st, reply) = call(
        &app,
        &c,
        Method::POST,
        "/v1/games/{id}/resign",
        &resign,
        None,
        running["token"].as_str(),
    )
    .await;
    assert_eq!(
        (st, reply["status"].as_str()),
        (200, Some("resigned")),
        "{reply}"
    );
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games",
        "/v1/games?status=over",
        None,
        None,
    )
    .await;
    assert_eq!(st, 400);

    // Errors: unknown game, unknown adversary, bad bodies, a route that does not exist.
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}",
        "/v1/games/nope",
        None,
        None,
    )
    .await;
    assert_eq!(st, 404);
    let (st, _) = create_game(&app, &c, json!({"adversary": "grid/nope@1"})).await;
    assert_eq!(st, 404);
    let (st, _) = create_game(&app, &c, json!({"adversary": "grid/map@1", "colour": 1})).await;
    assert_eq!(st, 400);
    let (st, _) = send_moves(
        &app,
        &c,
        &moves,
        Some(json!({"seq": 2, "moves": [{"goto": "1"}]})),
        t,
    )
    .await;
    assert_eq!(st, 410, "a finished game refuses before it parses");
    assert!(c.checked.get() >= 20);
    app.stop().await;
}

#[tokio::test]
async fn every_answer_of_line_and_rays_games_is_what_the_document_says() {
    let app = TestApp::start().await;
    let c = Contract::new();
    // Doubling on a short line, one command a request, to the end.
    let create = json!({"adversary": "line/door@1", "params": {"horizon": "64"}});
    let (st, game) = create_game(&app, &c, create).await;
    assert_eq!(st, 201);
    let id = game["id"].as_str().unwrap();
    let path = format!("/v1/games/{id}/moves");
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}",
        &format!("/v1/games/{id}"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let (mut length, mut turn, mut dir, mut seq) = (1u64, 1u64, "+", 0u64);
    loop {
        let body = json!({"seq": seq, "moves": [{"dir": dir, "length": length.to_string()}]});
        let (st, reply) = send_moves(&app, &c, &path, Some(body), game["token"].as_str()).await;
        assert_eq!(st, 200, "{reply}");
        seq += 1;
        if reply["status"] != "running" {
            assert!(
                reply["result"]["certificate"]["opportunities"].is_array(),
                "{reply}"
            );
            break;
        }
        (length, turn) = (3 * turn, 2 * turn);
        dir = if dir == "+" { "-" } else { "+" };
        assert!(seq < 40, "doubling ends on a horizon of 64");
    }
    for route in ["/v1/games/{id}", "/v1/games/{id}/result"] {
        let (st, _) = call(
            &app,
            &c,
            Method::GET,
            route,
            &route.replace("{id}", id),
            None,
            None,
        )
        .await;
        assert_eq!(st, 200);
    }
    // A command of the wrong shape for a line game, and a truncated line game.
    let create = json!({"adversary": "line/door@1", "params": {"horizon": 64, "max_commands": 1}});
    let (_, game) = create_game(&app, &c, create).await;
    let path = format!("/v1/games/{}/moves", game["id"].as_str().unwrap());
    let (st, _) = send_moves(
        &app,
        &c,
        &path,
        Some(json!({"seq": 0, "moves": "E"})),
        game["token"].as_str(),
    )
    .await;
    assert_eq!(st, 400);
    let body = json!({"seq": 0, "moves": [{"dir": "+", "length": "1/2"}]});
    let (st, reply) = send_moves(&app, &c, &path, Some(body), game["token"].as_str()).await;
    assert_eq!(
        (st, reply["status"].as_str()),
        (200, Some("truncated")),
        "{reply}"
    );

    // Rays: a cyclic doubling sent as one long batch; the game ends inside it.
    let create = json!({"adversary": "rays/star@1", "params": {"rays": 3, "horizon": 256}});
    let (st, game) = create_game(&app, &c, create).await;
    assert_eq!(st, 201);
    let id = game["id"].as_str().unwrap();
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/games/{id}",
        &format!("/v1/games/{id}"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200, "a rays game with no command yet");
    let commands: Vec<Value> = (0..40u32)
        .map(|i| json!({"ray": i % 3, "depth": (1u64 << (i / 2)).to_string()}))
        .collect();
    let path = format!("/v1/games/{id}/moves");
    let (st, reply) = send_moves(
        &app,
        &c,
        &path,
        Some(json!({"seq": 0, "moves": commands})),
        game["token"].as_str(),
    )
    .await;
    assert_eq!(
        (st, reply["game_status"].as_str()),
        (422, Some("finished")),
        "{reply}"
    );
    for route in ["/v1/games/{id}", "/v1/games/{id}/result"] {
        let (st, _) = call(
            &app,
            &c,
            Method::GET,
            route,
            &route.replace("{id}", id),
            None,
            None,
        )
        .await;
        assert_eq!(st, 200);
    }
    app.stop().await;
}

#[tokio::test]
async fn every_answer_of_the_tournament_routes_is_what_the_document_says() {
    let app = TestApp::start().await;
    let c = Contract::new();
    let spec = json!({"name": "contract", "entrants": [
        {"name": "p", "version": "1", "kind": "pull"},
        {"name": "h", "version": "1", "kind": "house", "strategy": "dfs"}],
        "cells": [square()], "seeds": [0]});
    let (st, t) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments",
        "/v1/tournaments",
        Some(spec),
        None,
    )
    .await;
    assert_eq!(st, 201);
    let id = t["id"].as_str().unwrap();
    let pull = t["entrants"][0]["token"].as_str().unwrap();
    let next = format!("/v1/tournaments/{id}/next");
    let (st, handed) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments/{id}/next",
        &next,
        None,
        Some(pull),
    )
    .await;
    assert_eq!(st, 200);
    let game = &handed["game"];
    let path = format!("/v1/games/{}/moves", game["id"].as_str().unwrap());
    let (st, reply) = send_moves(
        &app,
        &c,
        &path,
        Some(json!({"seq": 0, "moves": "ESWN"})),
        game["token"].as_str(),
    )
    .await;
    assert_eq!(
        (st, reply["status"].as_str()),
        (200, Some("finished")),
        "{reply}"
    );
    let (st, none) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments/{id}/next",
        &next,
        None,
        Some(pull),
    )
    .await;
    assert_eq!((st, &none["game"]), (200, &Value::Null));
    let (st, _) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments/{id}/next",
        &next,
        None,
        Some("wrong"),
    )
    .await;
    assert_eq!(st, 401);
    for route in [
        "/v1/tournaments/{id}",
        "/v1/tournaments/{id}/games",
        "/v1/tournaments/{id}/leaderboard",
    ] {
        let (st, _) = call(
            &app,
            &c,
            Method::GET,
            route,
            &route.replace("{id}", id),
            None,
            None,
        )
        .await;
        assert_eq!(st, 200);
    }
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/tournaments",
        "/v1/tournaments",
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let csv = format!("/v1/tournaments/{id}/leaderboard?format=csv");
    let (st, text) = call(
        &app,
        &c,
        Method::GET,
        "/v1/tournaments/{id}/leaderboard",
        &csv,
        None,
        None,
    )
    .await;
    assert!(
        st == 200 && text.as_str().is_some_and(|t| t.starts_with("rank,entrant")),
        "{text}"
    );
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/tournaments/{id}/plot.svg",
        &format!("/v1/tournaments/{id}/plot.svg"),
        None,
        None,
    )
    .await;
    assert_eq!(st, 200);
    let cancel = format!("/v1/tournaments/{id}/cancel");
    let (st, _) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments/{id}/cancel",
        &cancel,
        None,
        Some("wrong"),
    )
    .await;
    assert_eq!(st, 401);
    let (st, _) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments/{id}/cancel",
        &cancel,
        None,
        t["token"].as_str(),
    )
    .await;
    assert_eq!(st, 200);
    let (st, _) = call(
        &app,
        &c,
        Method::GET,
        "/v1/tournaments/{id}",
        "/v1/tournaments/nope",
        None,
        None,
    )
    .await;
    assert_eq!(st, 404);
    app.stop().await;
}

/// Rules across fields that JSON Schema cannot state: the document says them in words, and
/// the server answers a request that breaks one with a 400 naming the rule.
#[tokio::test]
async fn the_rules_the_schema_cannot_state_get_a_400_naming_them() {
    let app = TestApp::start().await;
    let c = Contract::new();
    let random = &c.doc["components"]["schemas"]["CreateGridRandomV1"]["properties"]["params"];
    assert!(
        random["description"]
            .as_str()
            .unwrap()
            .contains("cells` / 20"),
        "{random}"
    );
    let body = json!({"adversary": "grid/random@1", "params": {"cells": 40, "holes": 3}});
    let (st, problem) = create_game(&app, &c, body).await;
    assert_eq!(st, 400);
    assert!(
        problem["detail"].as_str().unwrap().contains("holes"),
        "{problem}"
    );
    let entrant = json!({"name": "a", "version": "1", "kind": "house", "strategy": "dfs"});
    let spec = json!({"name": "t", "entrants": [entrant, entrant], "cells": [square()]});
    let (st, problem) = call(
        &app,
        &c,
        Method::POST,
        "/v1/tournaments",
        "/v1/tournaments",
        Some(spec),
        None,
    )
    .await;
    assert_eq!(st, 400);
    assert!(
        problem["detail"].as_str().unwrap().contains("a@1"),
        "{problem}"
    );
    app.stop().await;
}

/// The patterns the document gives the numbers of the line and rays games accept exactly the
/// strings the server reads, and the positive pattern exactly the positive ones.
#[test]
fn the_number_patterns_are_what_the_server_reads() {
    use lowerbound::game::ratio::{
        POSITIVE_RATIONAL_PATTERN, RATIONAL_PATTERN, parse_protocol_number,
    };
    use num_traits::Signed;
    use proptest::prelude::*;
    let matcher = |pattern: &str| {
        jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&json!({"type": "string", "pattern": format!("^({pattern})$")}))
            .unwrap()
    };
    let any = matcher(RATIONAL_PATTERN);
    let positive = matcher(POSITIVE_RATIONAL_PATTERN);
    let check = |s: &str| {
        let read = parse_protocol_number(s);
        assert_eq!(any.is_valid(&json!(s)), read.is_some(), "{s:?}: {read:?}");
        assert_eq!(
            positive.is_valid(&json!(s)),
            read.as_ref().is_some_and(|q| q.is_positive()),
            "{s:?}: {read:?}"
        );
    };
    for s in [
        "0", "-0", "7/3", "-4", "0.25", "0.50", ".5", "5.", "+1", " 1", "1/0", "0/3", "007", "1e5",
        "",
    ] {
        check(s);
    }
    check(&"9".repeat(64));
    check(&"9".repeat(65));
    check(&format!("1/{}", "9".repeat(65)));
    proptest!(ProptestConfig::with_cases(4000), |(s in "[-+ ./0-9]{0,8}")| check(&s));
}

/// The JSON numbers the document admits for the numbers of the line games (a length, a turn
/// point, an error size, a horizon) are exactly the ones the server takes: 0, or of a
/// magnitude the server holds exactly within a string's 64 digits, and no larger than JSON
/// parsers hold integers exactly, which the document states as ranges. (A subnormal such as
/// `2.2250738585e-313` is a fraction of 324 digits, and a 64-digit integer is read rounded:
/// both refused by both.)
#[test]
fn the_json_numbers_the_document_admits_are_what_the_server_reads() {
    use lowerbound::game::line::{LineCommand, LineParams};
    use proptest::prelude::*;
    let doc: Value = serde_json::from_str(&lowerbound::openapi_json()).unwrap();
    let validator = |pointer: &str| {
        let mut schema = doc.clone();
        schema["$ref"] = json!(pointer);
        jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&schema)
            .unwrap()
    };
    let params = "#/components/schemas/CreateLineDoorV1/properties/params/properties";
    let length = validator("#/components/schemas/MoveExcursion/properties/length");
    let goto = validator("#/components/schemas/MoveTurnPoint/properties/goto");
    let delta = validator(&format!("{params}/delta"));
    let horizon = validator(&format!("{params}/horizon"));
    let check = |text: &str| {
        let Ok(x) = serde_json::from_str::<Value>(text) else {
            return;
        };
        let read = |v: Value| LineCommand::from_json(&v);
        assert_eq!(
            length.is_valid(&x),
            read(json!({"dir": "+", "length": x})).is_ok(),
            "length {text}"
        );
        assert_eq!(
            goto.is_valid(&x),
            read(json!({"goto": x})).is_ok(),
            "goto {text}"
        );
        let zero = x.as_f64() == Some(0.0);
        let model = if zero { "none" } else { "symmetric" };
        assert_eq!(
            delta.is_valid(&x),
            LineParams::from_json(&json!({"delta": x, "model": model})).is_ok(),
            "delta {text}"
        );
        assert_eq!(
            horizon.is_valid(&x),
            LineParams::from_json(&json!({"horizon": x})).is_ok(),
            "horizon {text}"
        );
    };
    for text in [
        "0",
        "-0.0",
        "0.1",
        "1e-7",
        "2.2250738585e-313",
        "5e-324",
        "1e-47",
        "9.99e-48",
        "-1e-47",
        "-9.99e-48",
        "1e64",
        "9.999999999999999e63",
        "-1e64",
        "-9.999999999999999e63",
        "1e300",
        "2",
        "1",
        "1.5",
        "0.999",
        "18446744073709551615",
        "18446744073709551616",
        "-18446744073709551615",
        "1e63",
        "2e63",
        "9223372036854775807",
        "-9223372036854775808",
        "-9223372036854775809",
        "1.8446744073709552e19",
        "1.844674407370955e19",
        "9999999999999999999999999999999999999999999999999999999999999998",
    ] {
        check(text);
    }
    proptest!(ProptestConfig::with_cases(3000), |(m in -9.999f64..9.999, e in -330i32..320)| {
        check(&format!("{m}e{e}"));
    });
}

/// Starts a hunt with `body` and checks the answer against the document.
async fn create_hunt(app: &TestApp, contract: &Contract, body: Value) -> (u16, Value) {
    call(
        app,
        contract,
        Method::POST,
        "/v1/hunts",
        "/v1/hunts",
        Some(body),
        None,
    )
    .await
}

#[tokio::test]
async fn every_answer_of_the_hunt_routes_is_what_the_document_says() {
    let app = TestApp::start().await;
    let contract = Contract::new();
    let (status, created) = create_hunt(
        &app,
        &contract,
        json!({"strategy": "smartdfs", "cells": 16, "games": 300, "box": {"rows": 4, "cols": 8}}),
    )
    .await;
    assert_eq!(status, 202, "{created}");
    let path = format!("/v1/hunts/{}", created["id"].as_str().unwrap());
    // While one runs, another is refused.
    let (status, _) = create_hunt(&app, &contract, json!({"strategy": "dfs"})).await;
    assert_eq!(status, 429);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        let (status, hunt) = call(
            &app,
            &contract,
            Method::GET,
            "/v1/hunts/{id}",
            &path,
            None,
            None,
        )
        .await;
        assert_eq!(status, 200);
        if hunt["status"] != "running" {
            assert_eq!(hunt["status"], "finished", "{hunt}");
            assert!(hunt["result"]["game"].is_string());
            break;
        }
        assert!(std::time::Instant::now() < deadline);
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    // Whole numbers may be spelt as floats, as JSON Schema's integers may.
    let (status, _) = create_hunt(
        &app,
        &contract,
        json!({"strategy": "dfs", "method": "exact", "box": {"rows": 2.0, "cols": 3}, "seed": 7.0}),
    )
    .await;
    assert_eq!(status, 202);
    let (status, _) = create_hunt(&app, &contract, json!({"strategy": "dfs", "cells": 100})).await;
    assert_eq!(status, 400);
    let (status, _) = call(
        &app,
        &contract,
        Method::GET,
        "/v1/hunts/{id}",
        "/v1/hunts/none",
        None,
        None,
    )
    .await;
    assert_eq!(status, 404);
    app.stop().await;
}

/// Every rule api/README.md lists as one JSON Schema cannot state: a request the document's
/// schema accepts, which the server refuses with 400 `validation_failed` naming the rule.
#[tokio::test]
async fn each_listed_cross_field_rule_is_schema_valid_and_refused_with_its_rule() {
    let app = TestApp::start().await;
    let c = Contract::new();
    let request_schema = |path: &str| {
        let mut schema = c.doc.clone();
        schema["$ref"] = json!(format!(
            "#/paths/{}/post/requestBody/content/application~1json/schema",
            escape(path)
        ));
        jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .build(&schema)
            .unwrap()
    };
    let cases = [
        (
            "/v1/games",
            json!({"adversary": "grid/map@1", "params": {"map": "empty-8-8", "rows": ["S."]}}),
            "exactly one of `map` and `rows`",
        ),
        (
            "/v1/games",
            json!({"adversary": "grid/map@1", "params": {"rows": ["S..", "."]}}),
            "all rows must have the same length",
        ),
        (
            "/v1/games",
            json!({"adversary": "grid/map@1", "params": {"rows": ["S.S"]}}),
            "exactly one start cell `S`",
        ),
        (
            "/v1/games",
            json!({"adversary": "grid/map@1", "params": {"rows": ["S.."], "start": [0, 0]}}),
            "`start` ([0,0]) goes with a named map",
        ),
        (
            "/v1/games",
            json!({"adversary": "grid/random@1", "params": {"cells": 40, "holes": 3}}),
            "holes",
        ),
        (
            "/v1/games",
            json!({"adversary": "line/door@1", "params": {"model": "none", "delta": "1/10"}}),
            "delta must be 0 when model is \"none\"",
        ),
        (
            "/v1/games",
            json!({"adversary": "line/door@1", "params": {"model": "symmetric", "delta": "3/2"}}),
            "delta must be a rational in (0, 1)",
        ),
        (
            "/v1/games",
            json!({"adversary": "rays/star@1", "params": {"rays": 6, "model": "none", "delta": "0", "horizon": 2}}),
            "no threshold for rays = 6",
        ),
        (
            "/v1/games",
            json!({"adversary": "grid/corridor-2@1", "pace_ms": 10}),
            "`pace_ms` goes with `house`",
        ),
        (
            "/v1/games",
            json!({"adversary": "line/door@1", "params": {"model": "symmetric", "delta": "1/10"}, "house": "geometric:2"}),
            "no line strategy \"geometric:2\"",
        ),
        (
            "/v1/tournaments",
            json!({"name": "t", "entrants": [{"name": "w", "version": "1", "kind": "webhook", "url": "http://xn--zz"}], "cells": [square()]}),
            "is not a URL",
        ),
        (
            "/v1/tournaments",
            json!({"name": "t", "entrants": [{"name": "w", "version": "1", "kind": "house", "strategy": "doubling"}], "cells": [square()]}),
            "no grid strategy \"doubling\"",
        ),
        (
            "/v1/hunts",
            json!({"strategy": "dfs", "method": "exact"}),
            "give `box`",
        ),
        (
            "/v1/hunts",
            json!({"strategy": "dfs", "method": "exact", "box": {"rows": 7, "cols": 8}}),
            "2 to 49 cells",
        ),
    ];
    for (path, body, rule) in cases {
        let errors: Vec<String> = request_schema(path)
            .iter_errors(&body)
            .map(|e| format!("{e} at {}", e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{body} is not schema-valid: {errors:?}");
        let (status, problem) =
            call(&app, &c, Method::POST, path, path, Some(body.clone()), None).await;
        assert_eq!(status, 400, "{body}: {problem}");
        assert_eq!(problem["code"], "validation_failed");
        assert!(
            problem["detail"].as_str().unwrap().contains(rule),
            "{body}: {problem} does not name {rule:?}"
        );
    }
    app.stop().await;
}
