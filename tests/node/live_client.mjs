// The live view's test client, on the protocol's own client library: connect to
// `flexhil run --live` (retrying until it listens), subscribe to every advertised channel,
// decode every message as JSON and validate it against its channel's JSON schema; when the
// server goes away (the run ended) or after the time limit, print per topic the messages
// received, the invalid ones and the first error, as one JSON object on stdout.
//
// usage: node live_client.mjs ws://127.0.0.1:PORT LIMIT_S
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import AjvModule from "ajv";

const { FoxgloveClient } = wsProtocol;
const Ajv = AjvModule.default ?? AjvModule;

const [url, limitArg] = process.argv.slice(2);
const limitMs = 1000 * Number(limitArg ?? 60);
const t0 = Date.now();
const ajv = new Ajv({ strict: false, validateFormats: false, allErrors: false });
const topics = new Map(); // channel id -> { topic, validate, received, invalid, error, seqs }
const bySub = new Map(); // subscription id -> channel id
const decoder = new TextDecoder();
let done = false;

function report(reason) {
  if (done) return;
  done = true;
  const out = { reason, channels: {} };
  for (const c of topics.values()) {
    out.channels[c.topic] = {
      schema: c.schemaName,
      received: c.received,
      invalid: c.invalid,
      first_error: c.error,
      first_seq: c.firstSeq,
      last_seq: c.lastSeq,
    };
  }
  process.stdout.write(JSON.stringify(out) + "\n");
  process.exit(0);
}

function connect() {
  if (Date.now() - t0 > limitMs) return report("no server");
  // the protocol's subprotocol as this client names it, and as the Foxglove SDK's server
  // names the same protocol (v1, schemas inline in the advertisement)
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]);
  let opened = false;
  ws.on("error", () => {
    if (!opened) setTimeout(connect, 50);
  });
  ws.on("open", () => {
    opened = true;
  });
  const client = new FoxgloveClient({ ws });
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      if (topics.has(ch.id)) continue;
      let validate = null;
      let error = null;
      try {
        validate = ajv.compile(JSON.parse(ch.schema));
      } catch (e) {
        error = `schema: ${e.message}`;
      }
      topics.set(ch.id, {
        topic: ch.topic,
        schemaName: ch.schemaName,
        validate,
        received: 0,
        invalid: 0,
        error,
        firstSeq: null,
        lastSeq: null,
      });
      bySub.set(client.subscribe(ch.id), ch.id);
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const c = topics.get(bySub.get(subscriptionId));
    if (!c) return;
    c.received += 1;
    try {
      const msg = JSON.parse(decoder.decode(data));
      if (!c.validate || !c.validate(msg)) {
        c.invalid += 1;
        c.error ??= JSON.stringify(c.validate ? c.validate.errors : "no schema");
      }
      if (typeof msg.seq === "number") {
        c.firstSeq ??= msg.seq;
        c.lastSeq = msg.seq;
      }
    } catch (e) {
      c.invalid += 1;
      c.error ??= `decode: ${e.message}`;
    }
  });
  client.on("close", () => {
    if (opened) report("server closed");
  });
}

setTimeout(() => report("time limit"), limitMs);
connect();
