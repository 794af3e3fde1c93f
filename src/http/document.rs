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
use crate::game::ratio::{
    JSON_NUMBER_MIN_EXPONENT, JSON_NUMBER_RANGE, POSITIVE_RATIONAL_PATTERN, RATIONAL_PATTERN,
};
use crate::house::MAX_PACE_MS;
use crate::strategy::line::STRATEGY_FACTOR_PATTERN;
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

/// Every `code` a problem of this server can carry (`ApiError::code`).
const CODES: &[&str] = &[
    "validation_failed",
    "unauthorized",
    "game_not_found",
    "adversary_not_found",
    "tournament_not_found",
    "not_found",
    "method_not_allowed",
    "seq_mismatch",
    "game_running",
    "game_finished",
    "payload_too_large",
    "unsupported_media_type",
    "illegal_move",
    "request_timeout",
    "rate_limited",
    "too_many_games",
    "store_unavailable",
    "game_contended",
    "not_ready",
    "internal",
];

/// The codes a problem answer of `description` carries: the word each of its `;`-separated
/// clauses starts with (`"seq_mismatch, with expected_seq"` has `seq_mismatch`; `"a: ...; or
/// b"` has both), where that word is one of [`CODES`].
fn codes_of(description: &str) -> Vec<String> {
    description
        .split(';')
        .map(|clause| clause.trim().trim_start_matches("or ").trim())
        .filter_map(|clause| clause.split([':', ',', ' ', '.']).next())
        .filter(|w| CODES.contains(w))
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

/// The JSON numbers the protocol takes from `minimum` (see [`JSON_NUMBER_MIN_EXPONENT`] and
/// [`JSON_NUMBER_RANGE`]: read as its double's shortest decimal, such a number keeps within a
/// string's 64 digits, and an integer is read exactly).
fn json_number(minimum: Value, maximum: Value) -> Value {
    json!({"type": "number", "minimum": minimum, "maximum": maximum,
        "description": "A JSON number, read exactly as the shortest decimal of its double (0.1 is 1/10). A number outside these bounds, or with more digits than a double holds, is written as a string."})
}

/// The smallest magnitude of a JSON number other than 0, as a JSON number: the double nearest
/// 10^[`JSON_NUMBER_MIN_EXPONENT`], which is written `1e-47`.
fn smallest_json_number() -> f64 {
    // Parsed, not `powi`, which can miss the nearest double by one unit.
    format!("1e{JSON_NUMBER_MIN_EXPONENT}")
        .parse()
        .expect("a decimal literal")
}

/// A number as the line and rays games take it: a string written as
/// [`RATIONAL_PATTERN`] says (`"7/3"`, `"-4"`, `"0.25"`), or a JSON number (read as the
/// decimal it is written as): 0, or of a magnitude from 1e-47, within `[-(2^63 - 1), 2^64 - 1]`.
fn rational() -> Value {
    let small = smallest_json_number();
    let (lo, hi) = JSON_NUMBER_RANGE;
    json!({"oneOf": [
        {"type": "string", "pattern": format!("^({RATIONAL_PATTERN})$")},
        {"type": "number", "const": 0},
        json_number(json!(small), json!(hi)),
        {"type": "number", "minimum": lo, "maximum": -small},
    ]})
}

/// A positive number, as [`rational`] writes it.
fn positive_rational() -> Value {
    json!({"oneOf": [
        {"type": "string", "pattern": format!("^({POSITIVE_RATIONAL_PATTERN})$")},
        json_number(json!(smallest_json_number()), json!(JSON_NUMBER_RANGE.1)),
    ]})
}

/// A search game's horizon D: an integer of at least 2, as a JSON integer (at most
/// 2^64 - 1, which JSON parsers hold exactly) or a string of at most 64 digits.
fn horizon() -> Value {
    json!({"oneOf": [
        whole(2),
        {"type": "string", "pattern": "^([2-9]|[1-9][0-9]{1,63})$"},
    ]})
}

/// An error size δ: 0, or a number in (0, 1) (a decimal string, or a fraction, which must be
/// below 1; a JSON number of at least 1e-47).
fn delta() -> Value {
    json!({"oneOf": [
        {"type": "string", "pattern": "^(0|0\\.[0-9]{0,63}[1-9]|(0|[1-9][0-9]{0,63})/[1-9][0-9]{0,63})$"},
        {"type": "number", "const": 0},
        {"type": "number", "minimum": smallest_json_number(), "exclusiveMaximum": 1},
    ]})
}

/// The commands a line or rays move request holds, named for the schemas of [`moves_schema`].
fn command_schemas(schemas: &mut Map<String, Value>) {
    let command = |description: &str, required: &[&str], properties: Value| json!({"type": "object", "description": description, "required": required, "additionalProperties": false, "properties": properties});
    schemas.insert(
        "MoveExcursion".into(),
        command(
            "A line game's excursion: walk a nominal length > 0 toward a side.",
            &["dir", "length"],
            json!({"dir": {"type": "string", "enum": ["+", "-"]}, "length": positive_rational()}),
        ),
    );
    schemas.insert(
        "MoveTurnPoint".into(),
        command(
            "A line game's turn point: walk to position x, |x| <= D (error-free games only).",
            &["goto"],
            json!({"goto": rational()}),
        ),
    );
    schemas.insert("MoveRayExcursion".into(), command("A rays game's excursion: out on ray j (0 <= j < m) to a depth > 0 and back.", &["ray", "depth"],
        json!({"ray": {"type": "integer", "minimum": 0, "maximum": 5}, "depth": positive_rational()})));
}

/// The `moves` of a move request: grid letters, or line or rays commands.
pub(super) fn moves_schema() -> Value {
    json!({
        "description": "Grid games: a string over N E S W. Line games: a list of excursions ({\"dir\": \"+\" | \"-\", \"length\": r}, r > 0) or turn points ({\"goto\": x}, |x| <= D, error-free games only). Rays games: a list of {\"ray\": j, \"depth\": r}, 0 <= j < m, r > 0. Moves of another family than the game's are refused with validation_failed, and so are a turn point beyond the horizon or a ray the game does not have (rules across the game and the request that the schema cannot state).",
        "oneOf": [
            {"type": "string", "pattern": "^[NESW]+$", "minLength": 1, "maxLength": MAX_GRID_MOVES_PER_REQUEST},
            {"type": "array", "minItems": 1, "maxItems": MAX_LINE_COMMANDS_PER_REQUEST, "items": {"oneOf": [
                {"$ref": "#/components/schemas/MoveExcursion"},
                {"$ref": "#/components/schemas/MoveTurnPoint"},
                {"$ref": "#/components/schemas/MoveRayExcursion"},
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

/// A webhook URL as the document admits it: `http://` or `https://`, a host of ASCII labels
/// (letters, digits, `-`; an international name as punycode) or an IPv4 address, an optional
/// port, and any path of printable ASCII. (The server takes any URL its parser takes; this is
/// the part of that a schema can state without admitting what the parser refuses.)
const WEBHOOK_URL_PATTERN: &str = concat!(
    "^[Hh][Tt][Tt][Pp][Ss]?://",
    "([A-Za-z]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?(\\.[A-Za-z]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*",
    "|((25[0-5]|2[0-4][0-9]|1[0-9][0-9]|[1-9]?[0-9])\\.){3}(25[0-5]|2[0-4][0-9]|1[0-9][0-9]|[1-9]?[0-9]))",
    "(:(6553[0-5]|655[0-2][0-9]|65[0-4][0-9]{2}|6[0-4][0-9]{3}|[1-5][0-9]{4}|[0-9]{1,4}))?",
    "(/[!-~]*)?$"
);

/// The house strategies of each family, as `house` and a house entrant's `strategy` take them.
fn house_pattern(family: &str) -> String {
    let f = STRATEGY_FACTOR_PATTERN;
    match family {
        "grid" => "^(dfs|smartdfs|cellexplore|greedy|random)$".into(),
        "line" => format!("^(doubling|aware|optimal|(geometric|iterations):({f}))$"),
        _ => format!("^(cyclic|cyclic:({f}))$"),
    }
}

/// The schema of an adversary's parameters in a request: the registry's, with the numbers of
/// the line and rays games in the forms the server reads, and the rules across parameters
/// that a schema cannot state written in its description.
fn params_schema(id: &str, registry_schema: &Value) -> Value {
    let mut params = registry_schema.clone();
    let p = &mut params["properties"];
    let rules = match id {
        "grid/map@1" => {
            "At most one of `map` and `rows` (neither: the default map); inline `rows` all of one length with exactly one `S`; a `start` only with `map`, on a free cell of it."
        }
        "grid/random@1" => "At most one hole per 20 cells: `holes` <= `cells` / 20.",
        "line/door@1" => {
            p["horizon"] = horizon();
            p["delta"] = delta();
            "`delta` is 0 exactly when `model` is `none` (its default), and in (0, 1) otherwise; `horizon` at most 2^512."
        }
        "rays/star@1" => {
            p["horizon"] = horizon();
            p["delta"] = delta();
            p["rays"]["enum"] = json!([2, 3, 4, 5, 6]);
            "The combination of `rays`, `model`, `delta` and `horizon` must be a row of the τ table (spec/line-adversary.md §4.3): `model` none with `delta` 0, or symmetric or multiplicative with `delta` 1/10 or 1/5; `horizon` 2^8, 2^10, 2^12 or 2^16 (any m), or 2^20 (m <= 3)."
        }
        _ => "",
    };
    // `null` reads as no parameters at all.
    params["type"] = json!(["object", "null"]);
    if !rules.is_empty() {
        params["description"] = json!(format!("Rules the schema cannot state: {rules}"));
    }
    params
}

/// The name of the schema of `POST /v1/games`'s body for adversary `id`: `grid/corridor-2@1`
/// has `CreateGridCorridor2V1`.
fn create_schema_name(id: &str) -> String {
    let (path, version) = id.split_once('@').unwrap_or((id, "1"));
    let mut name = String::from("Create");
    for word in path.split(|c: char| !c.is_ascii_alphanumeric()) {
        let mut chars = word.chars();
        if let Some(first) = chars.next() {
            name.push(first.to_ascii_uppercase());
            name.extend(chars);
        }
    }
    format!("{name}V{version}")
}

/// `POST /v1/games`'s body, one schema per adversary with its own parameters, told apart by
/// `adversary` (a discriminator), and the tournament cell of each adversary likewise.
fn adversary_schemas(generated: &Value, schemas: &mut Map<String, Value>) {
    let common = &generated["properties"];
    let mut mapping = Map::new();
    let mut cells = Map::new();
    for info in registry() {
        let id = info.id;
        let family = id.split('/').next().unwrap_or_default();
        let params = params_schema(id, &info.params);
        let name = create_schema_name(id);
        let mut properties = json!({
            "adversary": {"type": "string", "enum": [id]},
            "params": params,
            "seed": {"type": ["integer", "null"], "minimum": 0, "maximum": u64::MAX, "description": common["seed"]["description"]},
            "player": {"type": ["string", "null"], "maxLength": 100, "pattern": "^[^\\u0000]*$",
                       "description": common["player"]["description"]},
            "house": {"type": ["string", "null"], "pattern": house_pattern(family),
                      "description": common["house"]["description"]},
            "pace_ms": {"type": ["integer", "null"], "minimum": 0, "maximum": MAX_PACE_MS,
                        "description": format!("{} (A rule across fields.)", common["pace_ms"]["description"].as_str().unwrap_or_default())},
        });
        // Only a grid game has a step limit; line and ray games end by their own rules.
        if family == "grid" {
            properties["max_steps"] = json!({
                "type": ["integer", "null"], "minimum": 1, "maximum": MAX_STEPS_LIMIT,
                "description": common["max_steps"]["description"]});
        }
        schemas.insert(
            name.clone(),
            json!({
                "type": "object",
                "title": name,
                "description": format!("A `{id}` game: {}", info.title),
                "required": ["adversary"],
                "additionalProperties": false,
                "properties": properties,
            }),
        );
        mapping.insert(
            id.to_string(),
            json!(format!("#/components/schemas/{name}")),
        );
        let cell = name.replacen("Create", "TournamentCell", 1);
        schemas.insert(cell.clone(), json!({"type": "object", "title": cell, "description": format!("A cell of `{id}`."),
            "required": ["adversary"], "additionalProperties": false,
            "properties": {"adversary": {"type": "string", "enum": [id]}, "params": params_schema(id, &info.params)}}));
        cells.insert(
            id.to_string(),
            json!(format!("#/components/schemas/{cell}")),
        );
    }
    let cell_refs: Vec<Value> = cells.values().map(|r| json!({"$ref": r})).collect();
    let refs: Vec<Value> = mapping.values().map(|r| json!({"$ref": r})).collect();
    schemas.insert("CreateGame".into(), json!({
        "description": "`POST /v1/games` body: an adversary of `GET /v1/adversaries` and its parameters (missing ones take their defaults). An adversary that is not listed gets adversary_not_found; each adversary's rules across its parameters, which the schema cannot state, are in its `params` description and get validation_failed.",
        "oneOf": refs,
        "discriminator": {"propertyName": "adversary", "mapping": mapping},
        "examples": [{"adversary": "grid/corridor-2@1", "params": {"q": 1}}],
    }));
    schemas.insert("TournamentCell".into(), json!({
        "description": "An adversary with fixed parameters (defaults are filled in when the tournament is created).",
        "oneOf": cell_refs,
        "discriminator": {"propertyName": "adversary", "mapping": cells},
    }));
}

/// Tightens the generated schemas to what the server enforces.
fn tighten_schemas(schemas: &mut Map<String, Value>) {
    let generated = schemas.get("CreateGame").cloned().unwrap_or_default();
    adversary_schemas(&generated, schemas);
    command_schemas(schemas);
    if let Some(m) = schemas.get_mut("MoveRequest") {
        let description = m["properties"]["seq"]["description"].clone();
        m["properties"]["seq"] = whole(0);
        m["properties"]["seq"]["description"] = description;
        m["examples"] = json!([{"seq": 0, "moves": "EW"}]);
    }
    let name = json!({"type": "string", "pattern": "^[A-Za-z0-9._+-]{1,64}$"});
    let kind = |kind: &str, extra: Value, required: &[&str]| {
        let mut properties =
            json!({"name": name, "version": name, "kind": {"type": "string", "enum": [kind]}});
        for (k, v) in extra.as_object().into_iter().flatten() {
            properties[k] = v.clone();
        }
        let mut req = vec!["name", "version", "kind"];
        req.extend_from_slice(required);
        json!({"type": "object", "required": req, "additionalProperties": false, "properties": properties})
    };
    let entrants = [
        (
            "HouseEntrant",
            kind(
                "house",
                json!({"strategy": {"type": "string",
            "pattern": format!("^(dfs|smartdfs|cellexplore|greedy|random|doubling|aware|optimal|cyclic|(geometric|iterations|cyclic):({STRATEGY_FACTOR_PATTERN}))$"),
            "description": "grid: dfs, smartdfs, cellexplore, greedy, random; line: doubling, aware, optimal, geometric:<f>, iterations:<f>; rays: cyclic, cyclic:<f>. It must fit the family of every cell (a rule across the entrant and the cells)."}}),
                &["strategy"],
            ),
        ),
        ("PullEntrant", kind("pull", json!({}), &[])),
        (
            "WebhookEntrant",
            kind(
                "webhook",
                json!({"url": {"type": "string", "pattern": WEBHOOK_URL_PATTERN,
            "description": "An absolute http:// or https:// URL in ASCII (an international host name as punycode)."}}),
                &["url"],
            ),
        ),
    ];
    let mut mapping = Map::new();
    for (name, schema) in entrants {
        let kind = schema["properties"]["kind"]["enum"][0].clone();
        mapping.insert(
            kind.as_str().unwrap_or_default().into(),
            json!(format!("#/components/schemas/{name}")),
        );
        schemas.insert(name.into(), schema);
    }
    schemas.insert(
        "Entrant".into(),
        json!({
            "description": "An entrant, `name@version` once per tournament: a house strategy the server plays (one of `lowerbound play`'s, fit for every cell's family), a client that pulls its games, or a webhook the server calls.",
            "oneOf": mapping.values().map(|r| json!({"$ref": r})).collect::<Vec<_>>(),
            "discriminator": {"propertyName": "kind", "mapping": mapping},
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
    // A hunt's numbers, as the server reads them (whole floats too) within its limits.
    let bounded = |lo: u64, hi: u64, nullable: bool| {
        let t = if nullable {
            json!(["integer", "null"])
        } else {
            json!("integer")
        };
        json!({"type": t, "minimum": lo, "maximum": hi})
    };
    if let Some(b) = schemas.get_mut("HuntBox") {
        for side in ["rows", "cols"] {
            let description = b["properties"][side]["description"].clone();
            b["properties"][side] = bounded(1, u64::from(crate::hunts::MAX_HUNT_CELLS), false);
            b["properties"][side]["description"] = description;
        }
    }
    if let Some(h) = schemas.get_mut("CreateHunt") {
        let p = &mut h["properties"];
        for (key, lo, hi) in [
            ("cells", 2, u64::from(crate::hunts::MAX_HUNT_CELLS)),
            ("games", 1, crate::hunts::MAX_HUNT_GAMES),
            ("seed", 0, u64::MAX),
        ] {
            let description = p[key]["description"].clone();
            p[key] = bounded(lo, hi, true);
            p[key]["description"] = description;
        }
        h["examples"] = json!([{"strategy": "smartdfs", "cells": 30, "games": 2000}]);
    }
}

/// The links from a created game or tournament (and the answers that name a game) to the
/// operations on it. A link to the moves carries the game's token and its next `seq`; the
/// moves themselves are the client's to choose, of the game's own family.
fn links() -> Vec<(&'static str, &'static str, &'static str, Value)> {
    let game = |id: &str| json!({"path.id": id});
    let with_token = |id: &str, token: &str| json!({"path.id": id, "header.Authorization": format!("Bearer {{{token}}}")});
    let on_game = |id: &str| {
        json!({
            "GetGame": {"operationId": "get_game", "parameters": game(id)},
            "GetResult": {"operationId": "get_result", "parameters": game(id)},
            "GetReplay": {"operationId": "get_replay", "parameters": game(id)},
            "GetPicture": {"operationId": "get_picture", "parameters": game(id)},
            "GetPicturePng": {"operationId": "get_picture_png", "parameters": game(id)},
        })
    };
    let mut created = on_game("$response.body#/id");
    created["PostMoves"] = json!({"operationId": "post_moves",
        "parameters": with_token("$response.body#/id", "$response.body#/token"),
        "requestBody": {"seq": "$response.body#/seq"}});
    created["GameSocket"] = json!({"operationId": "game_socket",
        "parameters": {"path.id": "$response.body#/id", "query.token": "$response.body#/token"}});
    let mut moved = on_game("$request.path.id");
    moved["PostMoves"] = json!({"operationId": "post_moves",
        "parameters": {"path.id": "$request.path.id", "header.Authorization": "$request.header.Authorization"},
        "requestBody": {"seq": "$response.body#/seq"}});
    let mut handed_out = on_game("$response.body#/game/id");
    handed_out["PostMoves"] = json!({"operationId": "post_moves",
        "parameters": with_token("$response.body#/game/id", "$response.body#/game/token"),
        "requestBody": {"seq": "$response.body#/game/seq"}});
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
    let hunt =
        json!({"GetHunt": {"operationId": "get_hunt", "parameters": game("$response.body#/id")}});
    vec![
        ("/v1/games", "post", "201", created),
        ("/v1/hunts", "post", "202", hunt),
        ("/v1/games/{id}/moves", "post", "200", moved.clone()),
        ("/v1/games/{id}/moves", "post", "422", moved),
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
        "create_hunt" => {
            add_codes(
                responses,
                "429",
                "too_many_hunts: as many hunts as the server runs at once are running",
                &["too_many_hunts"],
                true,
            );
        }
        "get_hunt" => add_codes(
            responses,
            "404",
            "hunt_not_found",
            &["hunt_not_found"],
            false,
        ),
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

/// The request headers of a WebSocket opening handshake (RFC 6455, section 4.1), which the
/// socket route needs: without them it answers 400 (a plain GET is not a WebSocket).
fn handshake_headers() -> Vec<Value> {
    let header = |name: &str, schema: Value, description: &str| {
        json!({"name": name, "in": "header", "required": true, "schema": schema,
               "description": description})
    };
    vec![
        // As the server reads them: `Connection` holding `upgrade` in any case, `Upgrade`
        // equal to `websocket` in any case, the version 13, and a key of any form (RFC 6455
        // asks for 16 random bytes in base64; the server answers whatever it is sent).
        header(
            "Connection",
            json!({"type": "string", "pattern": "[Uu][Pp][Gg][Rr][Aa][Dd][Ee]"}),
            "Holds `Upgrade` (in any case), e.g. `Upgrade` or `keep-alive, Upgrade`.",
        ),
        header(
            "Upgrade",
            json!({"type": "string", "pattern": "^[Ww][Ee][Bb][Ss][Oo][Cc][Kk][Ee][Tt]$"}),
            "`websocket`.",
        ),
        header(
            "Sec-WebSocket-Version",
            json!({"type": "string", "enum": ["13"]}),
            "The protocol's version, 13.",
        ),
        header(
            "Sec-WebSocket-Key",
            json!({"type": "string"}),
            "16 random bytes in base64 (RFC 6455), which the 101 answers in \
             `Sec-WebSocket-Accept`.",
        ),
    ]
}

/// Rewrites component `name`, an `allOf` of a reference to a union of objects (a flattened
/// enum: `Place`, `FamilySnapshot`) and an object of its own, as the union of the merged
/// objects, each a component named by `branches` in the union's order: the same bodies, in a
/// form client generators take (they cannot take `allOf` a union).
fn distribute(schemas: &mut Map<String, Value>, name: &str, branches: &[&str]) {
    let Some(schema) = schemas.get(name).cloned() else {
        return;
    };
    let (Some(union_ref), Some(own)) = (
        schema["allOf"][0]["$ref"].as_str(),
        schema["allOf"].get(1).cloned(),
    ) else {
        return;
    };
    let union_name = union_ref.trim_start_matches("#/components/schemas/");
    let union = schemas[union_name].clone();
    let (keyword, forms) = match (union.get("oneOf"), union.get("anyOf")) {
        (Some(f), _) => ("oneOf", f.clone()),
        (_, Some(f)) => ("anyOf", f.clone()),
        _ => return,
    };
    let mut refs = Vec::new();
    for (form, branch) in forms.as_array().into_iter().flatten().zip(branches) {
        let mut properties = form["properties"].as_object().cloned().unwrap_or_default();
        properties.extend(own["properties"].as_object().cloned().unwrap_or_default());
        let mut required: Vec<Value> = form["required"].as_array().cloned().unwrap_or_default();
        required.extend(own["required"].as_array().cloned().unwrap_or_default());
        let description = format!(
            "{} {}",
            schema["description"].as_str().unwrap_or_default(),
            form["description"].as_str().unwrap_or_default()
        );
        schemas.insert(
            branch.to_string(),
            json!({"type": "object", "description": description.trim(),
            "required": required, "properties": properties}),
        );
        refs.push(json!({"$ref": format!("#/components/schemas/{branch}")}));
    }
    schemas.insert(
        name.to_string(),
        json!({"description": schema["description"], keyword: refs}),
    );
}

/// The names of the component schemas that some `allOf` refers to: they are parts of a larger
/// object, so they cannot be closed on their own.
fn parts_of_all_of(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::Object(o) => {
            if let Some(Value::Array(parts)) = o.get("allOf") {
                for part in parts {
                    if let Some(r) = part["$ref"].as_str() {
                        out.push(r.trim_start_matches("#/components/schemas/").to_string());
                    }
                }
            }
            o.values().for_each(|v| parts_of_all_of(v, out));
        }
        Value::Array(a) => a.iter().for_each(|v| parts_of_all_of(v, out)),
        _ => {}
    }
}

/// Says of every object the server writes that it has nothing more than its properties:
/// `additionalProperties: false` on a plain object, `unevaluatedProperties: false` on one made
/// of `allOf` parts (which cannot each be closed: each sees the others' properties as extra).
/// `open` is whether this schema is itself such a part. In what the server writes (`written`),
/// a property it leaves out when it has no value (not required) is never `null`: its
/// generated null alternative goes. (A request may send `null` for such a field.)
fn close(schema: &mut Value, open: bool, written: bool) {
    let Value::Object(o) = schema else { return };
    if o.contains_key("allOf") && !open {
        o.entry("unevaluatedProperties").or_insert(json!(false));
    }
    if o.contains_key("properties") && !open {
        o.entry("additionalProperties").or_insert(json!(false));
    }
    let required: Vec<String> = o
        .get("required")
        .and_then(Value::as_array)
        .map(|r| {
            r.iter()
                .filter_map(|k| k.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    if let Some(Value::Object(props)) = o.get_mut("properties") {
        for (key, prop) in props.iter_mut() {
            if written
                && !required.contains(key)
                && let Some(Value::Array(alts)) = prop.get_mut("oneOf")
                && alts.len() == 2
                && alts.iter().any(|a| a == &json!({"type": "null"}))
            {
                alts.retain(|a| a != &json!({"type": "null"}));
                let only = alts.remove(0);
                *prop = only;
            }
            if written
                && !required.contains(key)
                && let Some(Value::Array(types)) = prop.get("type")
            {
                let types: Vec<Value> = types.iter().filter(|t| *t != "null").cloned().collect();
                prop["type"] = match types.as_slice() {
                    [one] => one.clone(),
                    _ => Value::Array(types),
                };
            }
            close(prop, false, written);
        }
    }
    if let Some(items) = o.get_mut("items") {
        close(items, false, written);
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(Value::Array(alts)) = o.get_mut(key) {
            alts.iter_mut().for_each(|a| close(a, open, written));
        }
    }
    if let Some(Value::Array(parts)) = o.get_mut("allOf") {
        parts.iter_mut().for_each(|p| close(p, true, written));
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
    // A line and a rays game with no command yet have the same snapshot: its forms overlap
    // (any of them, not exactly one).
    if let Some(s) = schemas.get_mut("FamilySnapshot")
        && let Some(forms) = s.as_object_mut().and_then(|o| o.remove("oneOf"))
    {
        s["anyOf"] = forms;
    }
    for (name, branches) in [
        (
            "GameSnapshot",
            &["GridGameSnapshot", "LineGameSnapshot", "RaysGameSnapshot"][..],
        ),
        ("Target", &["TargetOnSide", "TargetOnRay"]),
        ("Unvisited", &["UnvisitedOnSide", "UnvisitedOnRay"]),
        ("Opportunity", &["OpportunityOnSide", "OpportunityOnRay"]),
    ] {
        distribute(schemas, name, branches);
    }
    schemas.remove("FamilySnapshot");
    schemas.remove("Place");
    let mut parts = Vec::new();
    parts_of_all_of(&Value::Object(schemas.clone()), &mut parts);
    // The problem answers (below) are `allOf` the Problem, the 422's members and a code.
    parts.extend(["Problem".to_string(), "IllegalMoveFields".to_string()]);
    for (name, schema) in schemas.iter_mut() {
        let request =
            name.starts_with("Create") && name != "CreatedGame" && name != "CreatedTournament"
                || name.starts_with("TournamentCell")
                || name.ends_with("Entrant")
                || name.starts_with("Move") && name != "MoveReplyBody"
                || ["TournamentSpec"].contains(&name.as_str());
        close(schema, parts.contains(name), !request);
    }
    // A PNG is bytes.
    schemas.insert(
        "Png".into(),
        json!({"type": "string", "format": "binary", "contentMediaType": "image/png"}),
    );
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
                    // Without it the server answers 401: it is required.
                    p["required"] = json!(true);
                }
                params.extend(handshake_headers());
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
            // The 422 of a move request is a problem with how far the request got.
            if op_id == "post_moves" {
                responses["422"]["content"]["application/problem+json"]["schema"] = json!({"allOf": [
                    {"$ref": "#/components/schemas/Problem"},
                    {"$ref": "#/components/schemas/IllegalMoveFields"},
                    {"type": "object", "properties": {"code": {"type": "string", "enum": ["illegal_move"]}}},
                ], "unevaluatedProperties": false});
            }
            // OpenAPI 3.1 cannot give the schema of an NDJSON body's lines (3.2's `itemSchema`
            // will): the body is text, and its lines' schema is named beside it.
            if let Some(ndjson) = responses
                .get_mut("200")
                .and_then(|r| r["content"].get_mut("application/x-ndjson"))
            {
                ndjson["schema"] = json!({"type": "string",
                    "description": "One JSON document per line, each a ReplayLine.",
                    "x-line-schema": {"$ref": "#/components/schemas/ReplayLine"}});
            }
            if let Some(png) = responses
                .get_mut("200")
                .and_then(|r| r["content"].get_mut("image/png"))
            {
                png["schema"] = json!({"$ref": "#/components/schemas/Png"});
            }
            // Only the moves, a tournament's cancel and its next game need a token.
            if op.get("security").is_none() {
                op["security"] = json!([]);
            }
        }
    }
    doc["servers"] = json!([{"url": "/", "description": "The server that serves this document"}]);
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
