//! The OpenAPI document made exact: what utoipa generates from the handlers, completed with what
//! the server does around them.
//!
//! The handlers declare their own answers; the layers every route passes through (the rate
//! limit, the body's size and deadline, its content type, the path's and the query's
//! decoding, the store) add answers of their own, and so do the rules a derive cannot state
//! (the moves' forms, each adversary's parameters, the limits the validation enforces).
//! Writing those once here, from the same constants the server enforces, keeps every
//! operation's list of statuses complete and the schemas as strict as the server; the links
//! from a created game or tournament to its operations let a client generator (or a fuzzer)
//! follow a resource from its creation.

use crate::game::adversary::registry;
use crate::game::engine::{
    MAX_GRID_MOVES_PER_REQUEST, MAX_LINE_COMMANDS_PER_REQUEST, MAX_STEPS_LIMIT,
};
use crate::tournament::spec::{MAX_CLAIM_TIMEOUT_SECS, MAX_GAMES, MAX_WEBHOOK_TIMEOUT_MS};
use serde_json::{Map, Value, json};

/// The problem codes each answer of the layers around the handlers carries.
struct Layer {
    status: &'static str,
    description: &'static str,
    codes: &'static [&'static str],
    retry_after: bool,
}

/// Answers any request may get before its handler runs, or from the store behind it.
const RATE_LIMITED: Layer = Layer {
    status: "429",
    description: "rate_limited: this address sends more requests per second than it may; nothing was done",
    codes: &["rate_limited"],
    retry_after: true,
};
const BODY_TOO_LARGE: Layer = Layer {
    status: "413",
    description: "payload_too_large: the body is over 524288 bytes",
    codes: &["payload_too_large"],
    retry_after: false,
};
const BODY_TOO_SLOW: Layer = Layer {
    status: "408",
    description: "request_timeout: the body did not arrive in time",
    codes: &["request_timeout"],
    retry_after: false,
};
const NOT_JSON: Layer = Layer {
    status: "415",
    description: "unsupported_media_type: the body must be sent as application/json",
    codes: &["unsupported_media_type"],
    retry_after: false,
};
const STORE_DOWN: Layer = Layer {
    status: "503",
    description: "store_unavailable: the store cannot be read or written now; nothing was applied",
    codes: &["store_unavailable"],
    retry_after: true,
};
const BAD_REQUEST: Layer = Layer {
    status: "400",
    description: "validation_failed: the path, the query or the body is not acceptable; the detail says what is",
    codes: &["validation_failed"],
    retry_after: false,
};

/// The `Problem` schema of every error answer (RFC 9457 with a stable `code`).
fn problem_schema() -> Value {
    json!({
        "type": "object",
        "description": "An RFC 9457 problem document. `code` is stable; `detail` says what was wrong and what would be accepted.",
        "required": ["type", "title", "status", "detail", "code"],
        "properties": {
            "type": {"type": "string", "pattern": "^urn:lowerbound:problem:[a-z_]+$"},
            "title": {"type": "string"},
            "status": {"type": "integer", "minimum": 400, "maximum": 599},
            "detail": {"type": "string"},
            "code": {"type": "string"},
            "expected_seq": {"type": "integer", "minimum": 0, "description": "seq_mismatch: the seq the game expects next"},
            "retry_after": {"type": "integer", "minimum": 1, "description": "rate_limited: seconds to wait"},
        }
    })
}

/// The codes a problem answer of `description` carries: the word each of its `;`-separated
/// clauses starts with (`"seq_mismatch, with expected_seq"` has `seq_mismatch`; `"a: ...; or
/// b"` has both), where that word is a code (lower case and `_`).
fn codes_of(description: &str) -> Vec<String> {
    description
        .split(';')
        .map(|clause| clause.trim().trim_start_matches("or ").trim())
        .filter_map(|clause| clause.split([':', ',', ' ', '.']).next())
        .filter(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_lowercase() || b == b'_'))
        .map(str::to_string)
        .collect()
}

/// A problem answer: the Problem schema with `code` one of `codes`, and `Retry-After` if the
/// problem has one.
fn problem_response(description: &str, codes: &[String], retry_after: bool) -> Value {
    let mut response = json!({
        "description": description,
        "content": {"application/problem+json": {"schema": {"allOf": [
            {"$ref": "#/components/schemas/Problem"},
            {"type": "object", "properties": {"code": {"type": "string", "enum": codes}}},
        ]}}},
    });
    if retry_after {
        response["headers"] = json!({"Retry-After": {"$ref": "#/components/headers/RetryAfter"}});
    }
    response
}

/// Adds the answer of `layer` to `responses`, merging its codes with those already listed.
fn add_layer(responses: &mut Map<String, Value>, layer: &Layer) {
    add_codes(
        responses,
        layer.status,
        layer.description,
        layer.codes,
        layer.retry_after,
    );
}

fn add_codes(
    responses: &mut Map<String, Value>,
    status: &str,
    description: &str,
    codes: &[&str],
    retry_after: bool,
) {
    let (mut all, mut text) = match responses.get(status) {
        Some(r) => {
            let d = r["description"].as_str().unwrap_or_default().to_string();
            (codes_of(&d), d)
        }
        None => (Vec::new(), String::new()),
    };
    for code in codes {
        if !all.iter().any(|c| c == code) {
            all.push(code.to_string());
            if !text.is_empty() {
                text.push_str("; or ");
            }
            text.push_str(description);
        }
    }
    if text.is_empty() {
        text = description.to_string();
    }
    responses.insert(
        status.to_string(),
        problem_response(&text, &all, retry_after),
    );
}

/// A rational number as the line and rays games take it: a string (`"7/3"`, `"-4"`, `"0.25"`)
/// or an integer.
fn rational() -> Value {
    json!({"oneOf": [
        {"type": "string", "pattern": "^-?(0|[1-9][0-9]*)(\\.[0-9]+)?$|^-?(0|[1-9][0-9]*)/[1-9][0-9]*$", "maxLength": 130},
        {"type": "integer"},
    ]})
}

/// The `moves` of a move request: grid letters, or line or rays commands.
fn moves_schema() -> Value {
    let command = |required: &[&str], properties: Value| json!({"type": "object", "required": required, "additionalProperties": false, "properties": properties});
    json!({
        "description": "Grid games: a string over N E S W. Line games: a list of excursions ({\"dir\": \"+\" | \"-\", \"length\": r}) or turn points ({\"goto\": r}). Rays games: a list of {\"ray\": j, \"depth\": r}. Moves of another family than the game's are refused with validation_failed.",
        "oneOf": [
            {"type": "string", "pattern": "^[NESW]+$", "minLength": 1, "maxLength": MAX_GRID_MOVES_PER_REQUEST},
            {"type": "array", "minItems": 1, "maxItems": MAX_LINE_COMMANDS_PER_REQUEST, "items": {"oneOf": [
                command(&["dir", "length"], json!({"dir": {"type": "string", "enum": ["+", "-"]}, "length": rational()})),
                command(&["goto"], json!({"goto": rational()})),
                command(&["ray", "depth"], json!({"ray": {"type": "integer", "minimum": 0}, "depth": rational()})),
            ]}},
        ],
        "examples": ["EEN", [{"dir": "+", "length": "1"}]],
    })
}

/// A whole number in `[lo, u64::MAX]`, as the server reads one (no `format`, whose `int64`
/// would cap it at 2^63 - 1).
fn whole(lo: u64) -> Value {
    json!({"type": "integer", "minimum": lo, "maximum": u64::MAX})
}

/// A property of `value`, required in a branch unless it is the parameter's default (then a
/// request may leave it out, and the default is what it gets).
fn pinned(
    properties: &mut Map<String, Value>,
    required: &mut Vec<&'static str>,
    key: &'static str,
    schema: Value,
    is_default: bool,
) {
    properties.insert(key.into(), schema);
    if !is_default {
        required.push(key);
    }
}

/// The parameters of `rays/star@1`, one branch per row of the τ table: the server has a
/// threshold for those combinations only.
fn rays_params() -> Vec<Value> {
    use crate::game::line::rays_tau_table;
    rays_tau_table()
        .iter()
        .map(|row| {
            let mut properties = Map::new();
            let mut required = Vec::new();
            pinned(
                &mut properties,
                &mut required,
                "rays",
                json!({"type": "integer", "const": row.rays}),
                row.rays == 3,
            );
            pinned(
                &mut properties,
                &mut required,
                "model",
                json!({"type": "string", "const": row.model.as_str()}),
                row.model.as_str() == "none",
            );
            let delta = row.delta.to_string();
            let deltas = if delta == "0" {
                json!(["0", 0])
            } else {
                json!([delta])
            };
            pinned(
                &mut properties,
                &mut required,
                "delta",
                json!({"enum": deltas}),
                delta == "0",
            );
            let horizon = 1u64 << row.log2_horizon;
            pinned(
                &mut properties,
                &mut required,
                "horizon",
                json!({"enum": [horizon.to_string(), horizon]}),
                row.log2_horizon == 20,
            );
            json!({"type": ["object", "null"], "additionalProperties": false,
                   "properties": properties, "required": required})
        })
        .collect()
}

/// The parameters of `line/door@1`: without errors (δ = 0), or with an error model and a δ in
/// (0, 1) written as a decimal; a horizon D >= 2 written as an integer of at most 64 digits.
/// (The server also takes fractions and decimals for D and fractions for δ.)
fn line_params(registry_schema: &Value) -> Vec<Value> {
    let base = &registry_schema["properties"];
    let horizon = json!({"anyOf": [
        {"type": "integer", "minimum": 2, "maximum": u64::MAX},
        {"type": "string", "pattern": "^([2-9]|[1-9][0-9]{1,63})$"},
    ]});
    let branch = |model: Value, delta: Value, required: &[&str]| {
        json!({"type": ["object", "null"], "additionalProperties": false, "required": required,
               "properties": {"horizon": horizon, "model": model, "delta": delta,
                              "rule": base["rule"], "max_commands": base["max_commands"]}})
    };
    vec![
        branch(json!({"const": "none"}), json!({"enum": ["0", 0]}), &[]),
        branch(
            json!({"enum": ["symmetric", "multiplicative"]}),
            json!({"type": "string", "pattern": "^0\\.[0-9]{0,62}[1-9]$"}),
            &["model", "delta"],
        ),
    ]
}

/// Every adversary id with a schema of the parameters it takes, one for each combination of
/// them that the schema states apart.
fn adversary_params() -> Vec<(&'static str, Value)> {
    let mut out = Vec::new();
    for info in registry() {
        let schemas = match info.id {
            "rays/star@1" => rays_params(),
            "line/door@1" => line_params(&info.params),
            _ => {
                let mut params = info.params.clone();
                params["type"] = json!(["object", "null"]);
                vec![params]
            }
        };
        out.extend(schemas.into_iter().map(|s| (info.id, s)));
    }
    out
}

/// A tournament's cell: an adversary and its parameters.
fn cell_schema() -> Value {
    let branches: Vec<Value> = adversary_params()
        .into_iter()
        .map(|(id, params)| {
            json!({"type": "object", "title": id, "required": ["adversary"], "additionalProperties": false,
                   "properties": {"adversary": {"type": "string", "const": id}, "params": params}})
        })
        .collect();
    json!({"description": "An adversary with fixed parameters (defaults are filled in when the tournament is created).",
           "anyOf": branches})
}

/// `POST /v1/games`'s body, one branch per adversary (and per combination of parameters the
/// adversary takes) with its own parameters.
fn create_game_schema(generated: &Value) -> Value {
    let common = &generated["properties"];
    let mut branches = Vec::new();
    for (id, params) in adversary_params() {
        let mut branch = json!({
            "type": "object",
            "title": id,
            "required": ["adversary"],
            "additionalProperties": false,
            "properties": {
                "adversary": {"type": "string", "const": id},
                "params": params,
                "seed": {"anyOf": [whole(0), {"type": "null"}], "description": common["seed"]["description"]},
                "player": {"type": ["string", "null"], "maxLength": 100, "pattern": "^[^\\u0000]*$",
                           "description": common["player"]["description"]},
            },
        });
        // Only a grid game has a step limit; line and ray games end by their own rules.
        if id.starts_with("grid/") {
            branch["properties"]["max_steps"] = json!({
                "type": ["integer", "null"], "minimum": 1, "maximum": MAX_STEPS_LIMIT,
                "description": common["max_steps"]["description"]});
        }
        branches.push(branch);
    }
    json!({
        "description": "`POST /v1/games` body: an adversary of `GET /v1/adversaries` and its parameters (missing ones take their defaults). An adversary that is not listed gets adversary_not_found; the rules of `grid/map@1` that the schema cannot state (inline rows of one length with one `S`, a start on a free cell of the map) get validation_failed.",
        "anyOf": branches,
        "examples": [{"adversary": "grid/corridor-2@1", "params": {"q": 1}}],
    })
}

/// Tightens the generated schemas to what the server enforces.
fn tighten_schemas(schemas: &mut Map<String, Value>) {
    let generated = schemas.get("CreateGame").cloned().unwrap_or_default();
    schemas.insert("CreateGame".into(), create_game_schema(&generated));
    if let Some(m) = schemas.get_mut("MoveRequest") {
        m["properties"]["moves"] = moves_schema();
        let description = m["properties"]["seq"]["description"].clone();
        m["properties"]["seq"] = whole(0);
        m["properties"]["seq"]["description"] = description;
        m["examples"] = json!([{"seq": 0, "moves": "EW"}]);
    }
    schemas.insert("Cell".into(), cell_schema());
    let name = json!({"type": "string", "pattern": "^[A-Za-z0-9._+-]{1,64}$"});
    let kind = |kind: &str, extra: Value, required: &[&str]| {
        let mut properties =
            json!({"name": name, "version": name, "kind": {"type": "string", "const": kind}});
        for (k, v) in extra.as_object().into_iter().flatten() {
            properties[k] = v.clone();
        }
        let mut req = vec!["name", "version", "kind"];
        req.extend_from_slice(required);
        json!({"type": "object", "required": req, "additionalProperties": false, "properties": properties})
    };
    schemas.insert(
        "Entrant".into(),
        json!({
            "description": "An entrant, `name@version` once per tournament: a house strategy the server plays (one of `lowerbound play`'s, fit for every cell's family), a client that pulls its games, or a webhook the server calls.",
            "oneOf": [
                kind("house", json!({"strategy": {"type": "string",
                    "pattern": "^(dfs|smartdfs|cellexplore|greedy|random|doubling|aware|optimal|cyclic|(geometric|iterations|cyclic):[0-9]+(\\.[0-9]+)?)$",
                    "description": "grid: dfs, smartdfs, cellexplore, greedy, random; line: doubling, aware, optimal, geometric:<f>, iterations:<f>; rays: cyclic, cyclic:<f>. It must fit the family of every cell."}}), &["strategy"]),
                kind("pull", json!({}), &[]),
                kind("webhook", json!({"url": {"type": "string", "pattern": "^[Hh][Tt][Tt][Pp][Ss]?://[^/?#\\s@]+(/\\S*)?$"}}), &["url"]),
            ],
        }),
    );
    schemas.remove("EntrantKind");
    if let Some(t) = schemas.get_mut("TournamentSpec") {
        let p = &mut t["properties"];
        p["name"]["minLength"] = json!(1);
        p["name"]["maxLength"] = json!(100);
        p["name"]["pattern"] = json!("\\S");
        p["entrants"]["minItems"] = json!(1);
        p["cells"]["minItems"] = json!(1);
        p["seeds"]["minItems"] = json!(1);
        p["seeds"]["uniqueItems"] = json!(true);
        p["seeds"]["items"] = whole(0);
        for (key, lo, hi) in [
            ("max_steps", 1, MAX_STEPS_LIMIT),
            ("concurrency", 1, 16),
            ("claim_timeout", 1, MAX_CLAIM_TIMEOUT_SECS),
            ("webhook_timeout_ms", 1, MAX_WEBHOOK_TIMEOUT_MS),
            ("webhook_attempts", 1, 10),
        ] {
            p[key]["minimum"] = json!(lo);
            p[key]["maximum"] = json!(hi);
        }
        t["description"] = json!(format!(
            "`POST /v1/tournaments` body: every entrant plays every cell with every seed, at most {MAX_GAMES} games in all."
        ));
        t["examples"] = json!([{"name": "t", "entrants": [{"name": "p", "version": "1", "kind": "pull"}],
                                 "cells": [{"adversary": "grid/corridor-2@1", "params": {"q": 1}}]}]);
    }
}

/// The links from a created game or tournament (and the answers that name a game) to the
/// operations on it.
fn links() -> Vec<(&'static str, &'static str, &'static str, Value)> {
    let game = |id: &str| json!({"path.id": id});
    let with_token = |id: &str, token: &str| json!({"path.id": id, "header.Authorization": format!("Bearer {{{token}}}")});
    let on_game = |id: &str| {
        json!({
            "GetGame": {"operationId": "get_game", "parameters": game(id)},
            "GetResult": {"operationId": "get_result", "parameters": game(id)},
            "GetReplay": {"operationId": "get_replay", "parameters": game(id)},
            "GetPicture": {"operationId": "get_picture", "parameters": game(id)},
        })
    };
    let mut created = on_game("$response.body#/id");
    created["PostMoves"] = json!({"operationId": "post_moves",
        "parameters": with_token("$response.body#/id", "$response.body#/token"),
        "requestBody": {"seq": "$response.body#/seq", "moves": "E"}});
    let mut handed_out = on_game("$response.body#/game/id");
    handed_out["PostMoves"] = json!({"operationId": "post_moves",
        "parameters": with_token("$response.body#/game/id", "$response.body#/game/token"),
        "requestBody": {"seq": "$response.body#/game/seq", "moves": "E"}});
    let tournament = json!({
        "GetTournament": {"operationId": "get_tournament", "parameters": game("$response.body#/id")},
        "ListGames": {"operationId": "list_games", "parameters": game("$response.body#/id")},
        "GetLeaderboard": {"operationId": "get_leaderboard", "parameters": game("$response.body#/id")},
        "GetPlot": {"operationId": "get_plot", "parameters": game("$response.body#/id")},
        "CancelTournament": {"operationId": "cancel_tournament",
            "parameters": with_token("$response.body#/id", "$response.body#/token")},
        "NextGame": {"operationId": "next_game",
            "parameters": with_token("$response.body#/id", "$response.body#/entrants/0/token")},
    });
    vec![
        ("/v1/games", "post", "201", created),
        (
            "/v1/games/{id}/moves",
            "post",
            "200",
            on_game("$request.path.id"),
        ),
        (
            "/v1/games/{id}/moves",
            "post",
            "422",
            on_game("$request.path.id"),
        ),
        ("/v1/tournaments", "post", "201", tournament),
        ("/v1/tournaments/{id}/next", "post", "200", handed_out),
    ]
}

/// Operations' answers that only they give, beyond the layers.
fn own_answers(op: &str, responses: &mut Map<String, Value>) {
    match op {
        "post_moves" => {
            add_codes(
                responses,
                "400",
                "validation_failed: moves of another family than the game's, or not moves at all",
                &["validation_failed"],
                false,
            );
            add_codes(
                responses,
                "404",
                "game_not_found",
                &["game_not_found"],
                false,
            );
            add_codes(
                responses,
                "503",
                "game_contended: other server instances kept moving the game while this one judged the request; nothing was applied, retry it",
                &["game_contended"],
                true,
            );
        }
        "create_game" => {
            add_codes(
                responses,
                "429",
                "too_many_games: this address has as many running games as it may",
                &["too_many_games"],
                true,
            );
        }
        "game_socket" => add_codes(
            responses,
            "400",
            "validation_failed: not a WebSocket upgrade request",
            &["validation_failed"],
            false,
        ),
        "next_game" => add_codes(
            responses,
            "400",
            "validation_failed: the game handed out could not be set up for this entrant",
            &["validation_failed"],
            false,
        ),
        _ => {}
    }
}

/// The document, exact.
pub fn exact(mut doc: Value) -> Value {
    let components = doc["components"]
        .as_object_mut()
        .expect("the document has components");
    let schemas = components
        .entry("schemas")
        .or_insert_with(|| json!({}))
        .as_object_mut()
        .expect("schemas is an object");
    schemas.insert("Problem".into(), problem_schema());
    tighten_schemas(schemas);
    components.insert(
        "headers".into(),
        json!({"RetryAfter": {"description": "Seconds to wait before retrying", "required": true,
                              "schema": {"type": "integer", "minimum": 1}}}),
    );
    let paths = doc["paths"]
        .as_object_mut()
        .expect("the document has paths");
    for (path, item) in paths.iter_mut() {
        for (_, op) in item.as_object_mut().expect("a path item").iter_mut() {
            let op_id = op["operationId"].as_str().unwrap_or_default().to_string();
            let has_body = op.get("requestBody").is_some();
            let has_params = op
                .get("parameters")
                .and_then(Value::as_array)
                .is_some_and(|p| !p.is_empty());
            if op_id == "game_socket"
                && let Some(params) = op["parameters"].as_array_mut()
            {
                for p in params.iter_mut().filter(|p| p["name"] == "token") {
                    p["schema"] = json!({"type": "string"});
                }
            }
            let responses = op["responses"].as_object_mut().expect("responses");
            // Every problem the handler declares gets the Problem schema.
            let declared: Vec<(String, String)> = responses
                .iter()
                .filter(|(status, _)| status.starts_with('4') || status.starts_with('5'))
                .map(|(s, r)| {
                    (
                        s.clone(),
                        r["description"].as_str().unwrap_or_default().to_string(),
                    )
                })
                .collect();
            for (status, description) in declared {
                let codes = codes_of(&description);
                let retry = matches!(status.as_str(), "429" | "503");
                responses.insert(status, problem_response(&description, &codes, retry));
            }
            add_layer(responses, &RATE_LIMITED);
            add_layer(responses, &BODY_TOO_LARGE);
            add_layer(responses, &BODY_TOO_SLOW);
            if has_body {
                add_layer(responses, &NOT_JSON);
            }
            if has_body || has_params {
                add_layer(responses, &BAD_REQUEST);
            }
            if path != "/v1/adversaries" {
                add_layer(responses, &STORE_DOWN);
            }
            own_answers(&op_id, responses);
        }
    }
    for (path, method, status, links) in links() {
        if let Some(r) = doc["paths"][path][method]["responses"].get_mut(status) {
            r["links"] = links;
        }
    }
    doc
}

#[cfg(test)]
mod tests {
    use super::codes_of;

    #[test]
    fn a_description_names_its_codes() {
        assert_eq!(
            codes_of("seq_mismatch, with expected_seq"),
            ["seq_mismatch"]
        );
        assert_eq!(
            codes_of(
                "too_many_games: this address has as many running games as it may; or rate_limited"
            ),
            ["too_many_games", "rate_limited"]
        );
        assert_eq!(codes_of("game_not_found"), ["game_not_found"]);
        assert_eq!(
            codes_of("unauthorized: the organiser token is missing or wrong"),
            ["unauthorized"]
        );
        assert!(codes_of("An SVG picture").is_empty());
    }
}
