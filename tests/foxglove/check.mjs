// Checks urban-swarm's outputs with Foxglove's own packages (tests/foxglove/README.md):
//
//   node check.mjs mcap FILE...            every channel and message of recordings
//   node --experimental-websocket check.mjs ws URL [--seconds S] [--connect-s S]
//                                          a live or replayed run, then a close(1000)
//   node check.mjs vendor DIR              writes the package's schemas the world embeds
//   node check.mjs selftest                the checks reject what Foxglove rejects
//
// For every channel: its schema is parsed the way Foxglove Studio turns a JSON Schema into
// message definitions (studioParse below), a `foxglove.*` schema must be the one
// @foxglove/schemas publishes, and every message must validate (ajv) against the published
// schema (or, for our own types, against the embedded one). Prints one JSON summary line on
// stdout; exits 1 when anything failed, 2 on bad usage.

import { createRequire } from "node:module";
import { readFileSync, writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { isDeepStrictEqual } from "node:util";
import { McapStreamReader } from "@mcap/core";
import decompressLz4 from "@foxglove/wasm-lz4";
import Ajv from "ajv";

const require = createRequire(import.meta.url);
const published = require("@foxglove/schemas/jsonschema");

/** The `foxglove.*` types the world records; `vendor` writes these. */
const RECORDED = ["SceneUpdate", "FrameTransforms", "PoseInFrame", "Log"];

/** Failures, the first few kept with their reasons. */
class Tally {
  constructor() {
    this.failures = 0;
    this.first = [];
  }
  fail(what) {
    this.failures += 1;
    if (this.first.length < 20) this.first.push(what);
  }
}

/**
 * Turns a JSON Schema into message definitions by the rules Foxglove Studio applies to a
 * `jsonschema` channel (its `parseJsonSchema`, re-implemented here from reading it: the package
 * that holds it is not published), and throws where Studio would: every object needs `"type": "object"`
 * and `properties`; a field is a boolean, number, integer, string (plain or base64), object,
 * numeric `oneOf` enumeration, or an array whose `items` has one of those scalar types or is an
 * object. Returns the number of definitions it made.
 */
export function studioParse(schema, path) {
  let definitions = 0;
  const object = (s, at) => {
    if (s === null || typeof s !== "object" || s.type !== "object") {
      throw new Error(`${at}: expected "type": "object", got ${JSON.stringify(s?.type)}`);
    }
    if (s.properties === null || typeof s.properties !== "object") {
      throw new Error(`${at}: an object without "properties"`);
    }
    definitions += 1;
    for (const [name, field] of Object.entries(s.properties)) {
      const here = `${at}.${name}`;
      if (Array.isArray(field.oneOf)) {
        if (!field.oneOf.every((alt) => typeof alt.const === "number")) {
          throw new Error(`${here}: oneOf alternatives must have number values`);
        }
        continue;
      }
      switch (field.type) {
        case "boolean":
        case "number":
        case "integer":
          break;
        case "string":
          if (field.contentEncoding !== undefined && field.contentEncoding !== "base64") {
            throw new Error(`${here}: unsupported contentEncoding ${JSON.stringify(field.contentEncoding)}`);
          }
          break;
        case "object":
          object(field, here);
          break;
        case "array": {
          const items = field.items;
          if (items === null || typeof items !== "object") {
            throw new Error(`${here}: an array without "items"`);
          }
          if (items.type === "object") {
            object(items, here);
          } else if (items.type === "string") {
            if (items.contentEncoding !== undefined) {
              throw new Error(`${here}: unsupported contentEncoding for array items`);
            }
          } else if (!["boolean", "number", "integer"].includes(items.type)) {
            throw new Error(`${here}: unsupported array item type ${JSON.stringify(items.type)}`);
          }
          break;
        }
        default:
          throw new Error(`${here}: unsupported type ${JSON.stringify(field.type)}`);
      }
    }
  };
  object(schema, path);
  return definitions;
}

/** One channel as checked: its validator, or why it has none. */
class Channels {
  constructor(tally) {
    this.tally = tally;
    this.ajv = new Ajv({ allErrors: false, strict: false });
    this.byId = new Map();
    this.validators = new Map();
  }

  /** Registers a channel; `schemaText` is the schema it was recorded or advertised with. */
  add(id, topic, schemaName, schemaText) {
    let schema;
    try {
      schema = JSON.parse(schemaText);
    } catch (e) {
      this.tally.fail(`${topic}: schema is not JSON: ${e.message}`);
      this.byId.set(id, { topic, validate: null });
      return;
    }
    try {
      studioParse(schema, schemaName);
    } catch (e) {
      this.tally.fail(`${topic}: Studio would reject the schema: ${e.message}`);
    }
    let reference = schema;
    if (schemaName.startsWith("foxglove.")) {
      reference = published[schemaName.slice("foxglove.".length)];
      if (reference === undefined) {
        this.tally.fail(`${topic}: ${schemaName} is not a published Foxglove schema`);
        reference = schema;
      } else if (!isDeepStrictEqual(schema, reference)) {
        this.tally.fail(`${topic}: the embedded ${schemaName} is not the one @foxglove/schemas publishes`);
      }
    }
    if (!this.validators.has(schemaName)) {
      try {
        this.validators.set(schemaName, this.ajv.compile(reference));
      } catch (e) {
        this.tally.fail(`${topic}: ajv cannot compile ${schemaName}: ${e.message}`);
        this.validators.set(schemaName, null);
      }
    }
    this.byId.set(id, { topic, validate: this.validators.get(schemaName) });
  }

  /** Validates one message's JSON bytes on channel `id`. */
  message(id, bytes) {
    const channel = this.byId.get(id);
    if (channel === undefined) {
      this.tally.fail(`a message on unknown channel ${id}`);
      return;
    }
    let value;
    try {
      value = JSON.parse(new TextDecoder().decode(bytes));
    } catch (e) {
      this.tally.fail(`${channel.topic}: a message that is not JSON: ${e.message}`);
      return;
    }
    if (channel.validate && !channel.validate(value)) {
      const e = channel.validate.errors[0];
      this.tally.fail(`${channel.topic}: ${e.instancePath || "/"} ${e.message}`);
    }
  }
}

async function checkMcap(files) {
  await decompressLz4.isLoaded;
  const tally = new Tally();
  const runs = [];
  for (const file of files) {
    const channels = new Channels(tally);
    const reader = new McapStreamReader({
      decompressHandlers: { lz4: (buffer, size) => decompressLz4(buffer, Number(size)) },
      validateCrcs: true,
    });
    reader.append(readFileSync(file));
    const schemas = new Map();
    let messages = 0;
    let ended = false;
    for (let record; (record = reader.nextRecord()); ) {
      switch (record.type) {
        case "Schema":
          if (record.encoding !== "jsonschema") tally.fail(`${file}: schema ${record.name} is ${record.encoding}`);
          schemas.set(record.id, record);
          break;
        case "Channel": {
          const schema = schemas.get(record.schemaId);
          if (record.messageEncoding !== "json") tally.fail(`${record.topic}: encoding ${record.messageEncoding}`);
          if (schema === undefined) {
            tally.fail(`${record.topic}: no schema ${record.schemaId}`);
            break;
          }
          channels.add(record.id, record.topic, schema.name, new TextDecoder().decode(schema.data));
          break;
        }
        case "Message":
          channels.message(record.channelId, record.data);
          messages += 1;
          break;
        case "Footer":
          ended = true;
          break;
        default:
          break;
      }
    }
    if (!ended) tally.fail(`${file}: no footer (the file is cut off)`);
    runs.push({ file, channels: channels.byId.size, messages });
  }
  return { mode: "mcap", runs, failures: tally.failures, first_failures: tally.first };
}

async function checkWebSocket(url, seconds, connectS) {
  if (typeof WebSocket !== "function") {
    throw new Error("no WebSocket client: run node with --experimental-websocket (Node 20)");
  }
  const tally = new Tally();
  const channels = new Channels(tally);
  const subscriptionChannel = new Map();
  const deadline = Date.now() + connectS * 1000;
  let socket;
  for (;;) {
    socket = new WebSocket(url, ["foxglove.websocket.v1"]);
    socket.binaryType = "arraybuffer";
    const opened = await new Promise((resolve) => {
      socket.onopen = () => resolve(true);
      socket.onerror = () => resolve(false);
    });
    if (opened) break;
    if (Date.now() > deadline) throw new Error(`no server at ${url} within ${connectS} s`);
    await new Promise((r) => setTimeout(r, 200));
  }
  if (socket.protocol !== "foxglove.websocket.v1") tally.fail(`subprotocol ${JSON.stringify(socket.protocol)}`);
  let messages = 0;
  let topics = [];
  let serverClosed = false;
  const closed = new Promise((resolve) => {
    socket.onclose = (e) => resolve({ code: e.code, reason: e.reason, clean: e.wasClean });
  });
  socket.onerror = () => {};
  let advertised;
  const gotAdvertise = new Promise((resolve) => (advertised = resolve));
  socket.onmessage = (event) => {
    if (typeof event.data === "string") {
      const op = JSON.parse(event.data);
      if (op.op === "advertise") {
        const subscriptions = [];
        for (const c of op.channels) {
          if (c.encoding !== "json" || c.schemaEncoding !== "jsonschema") tally.fail(`${c.topic}: encodings`);
          channels.add(c.id, c.topic, c.schemaName, c.schema);
          topics.push(c.topic);
          subscriptionChannel.set(subscriptions.length, c.id);
          subscriptions.push({ id: subscriptions.length, channelId: c.id });
        }
        socket.send(JSON.stringify({ op: "subscribe", subscriptions }));
        advertised();
      }
      return;
    }
    const bytes = new Uint8Array(event.data);
    const view = new DataView(event.data);
    if (bytes[0] !== 1) return;
    const channel = subscriptionChannel.get(view.getUint32(1, true));
    channels.message(channel, bytes.subarray(13));
    messages += 1;
  };
  const early = closed.then((c) => {
    serverClosed = true;
    return c;
  });
  await Promise.race([gotAdvertise, early]);
  await Promise.race([new Promise((r) => setTimeout(r, seconds * 1000)), early]);
  // Read before closing: the close event sets `serverClosed` too.
  const weClosed = !serverClosed;
  if (weClosed) socket.close(1000, "done");
  const close = await closed;
  if (close.code !== 1000) {
    tally.fail(`${weClosed ? "our close(1000) was answered" : "the server closed"} with ${close.code}`);
  }
  topics = [...new Set(topics)].sort();
  return {
    mode: "ws",
    url,
    channels: topics.length,
    topics,
    messages,
    close_code: close.code,
    close_clean: close.clean,
    server_closed_first: !weClosed,
    failures: tally.failures,
    first_failures: tally.first,
  };
}

function vendor(dir) {
  mkdirSync(dir, { recursive: true });
  const version = require("@foxglove/schemas/package.json").version;
  for (const name of RECORDED) {
    writeFileSync(join(dir, `${name}.json`), JSON.stringify(published[name]));
  }
  writeFileSync(join(dir, "VERSION"), `@foxglove/schemas ${version}\n`);
  return { mode: "vendor", dir, version, schemas: RECORDED };
}

/** The checks themselves fail where they must: on the schema and the message faults Foxglove's
 *  tools were seen to reject in our recordings before. */
function selftest() {
  const rejected = [];
  const arrayWithoutItems = { type: "object", properties: { metadata: { type: "array" } } };
  try {
    studioParse(arrayWithoutItems, "t");
  } catch (e) {
    rejected.push(`studio parse: ${e.message}`);
  }
  try {
    studioParse({ type: "object", properties: { n: { type: ["number", "null"] } } }, "t");
  } catch (e) {
    rejected.push(`studio parse: ${e.message}`);
  }
  const tally = new Tally();
  const channels = new Channels(tally);
  channels.add(1, "/scene", "foxglove.SceneUpdate", JSON.stringify(published.SceneUpdate));
  channels.message(1, new TextEncoder().encode(JSON.stringify({ entities: [] })));
  channels.add(2, "/own", "foxglove.SceneUpdate", JSON.stringify({ title: "x", type: "object", properties: {} }));
  rejected.push(...tally.first);
  // Each fault must be rejected for its own reason, not any four.
  const expected = [
    "t.metadata: an array without \"items\"",
    "t.n: unsupported type",
    "/scene: / must have required property 'deletions'",
    "/own: the embedded foxglove.SceneUpdate is not the one @foxglove/schemas publishes",
  ];
  const missing = expected.filter((e) => !rejected.some((r) => r.includes(e)));
  const ok = missing.length === 0 && rejected.length === expected.length;
  return { mode: "selftest", rejected, failures: ok ? 0 : 1, first_failures: ok ? [] : [`not rejected as expected: ${JSON.stringify(missing)}`] };
}

function usage() {
  process.stderr.write("usage: node check.mjs mcap FILE... | ws URL [--seconds S] [--connect-s S] | vendor DIR | selftest\n");
  process.exit(2);
}

function option(args, name, fallback) {
  const i = args.indexOf(name);
  if (i < 0) return fallback;
  const v = Number(args[i + 1]);
  if (!Number.isFinite(v) || v < 0) usage();
  return v;
}

const [mode, ...args] = process.argv.slice(2);
let result;
try {
  if (mode === "mcap" && args.length > 0) result = await checkMcap(args);
  else if (mode === "ws" && args.length > 0) {
    result = await checkWebSocket(args[0], option(args, "--seconds", 3), option(args, "--connect-s", 30));
  } else if (mode === "vendor" && args.length === 1) result = vendor(args[0]);
  else if (mode === "selftest") result = selftest();
  else usage();
} catch (e) {
  process.stderr.write(`check.mjs: ${e.message}\n`);
  process.exit(1);
}
process.stdout.write(`${JSON.stringify(result)}\n`);
for (const f of result.first_failures ?? []) process.stderr.write(`FAIL ${f}\n`);
process.exit(result.failures > 0 ? 1 : 0);
