// A stranger's client of the live parameters, written from the README and the protocol
// library's public API alone: connect to `flexhil run --live` (retrying until it listens),
// subscribe to every channel (so that `--live-wait` starts the loop) and to the updates of
// the parameters it will set, list every parameter, then, once the run's samples flow, send
// each step's setParameters (by default the force set-point and the position gain to new
// values in their range, then the force set-point to an out-of-range value). Every answer of
// the server is printed as one JSON line on stdout:
//   {"event":"serverInfo", capabilities, ...}
//   {"event":"parameterValues", id, parameters, t_s}   (t_s: the run's latest t_s seen)
//   {"event":"status", level, message, id, t_s}
//   {"event":"sent", op, id, parameters, t_s}
//   {"event":"end", reason, messages}
//
// usage: node live_parameters_client.mjs ws://127.0.0.1:PORT LIMIT_S [STEP...]
//   STEP: AFTER_S:NAME=VALUE[,NAME=VALUE...], one setParameters request (id "step-N", N from 1)
//   sent AFTER_S wall seconds after the first sample arrived, then a getParameters of the same
//   names (id "after-N"). VALUE is a JSON value (a number, "text", null). Default steps:
//   1:reference.force_n=12,controller.hybrid.kp_n_m_per_rad=150  2:reference.force_n=-5
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, limitArg, ...stepArgs] = process.argv.slice(2);
const limitMs = 1000 * Number(limitArg ?? 60);
const DEFAULT_STEPS = [
  "1:reference.force_n=12,controller.hybrid.kp_n_m_per_rad=150",
  "2:reference.force_n=-5",
];
const steps = (stepArgs.length ? stepArgs : DEFAULT_STEPS).map((arg, i) => {
  const colon = arg.indexOf(":");
  const parameters = arg
    .slice(colon + 1)
    .split(",")
    .map((kv) => {
      const eq = kv.indexOf("=");
      return { name: kv.slice(0, eq), value: JSON.parse(kv.slice(eq + 1)) };
    });
  return { id: `step-${i + 1}`, afterMs: 1000 * Number(arg.slice(0, colon)), parameters, sent: false };
});
const t0 = Date.now();
const decoder = new TextDecoder();
let done = false;
let messages = 0;
let lastT = null; // the latest `t_s` of any sample received: the run's clock as the viewer sees it

function line(obj) {
  process.stdout.write(JSON.stringify(obj) + "\n");
}

function end(reason) {
  if (done) return;
  done = true;
  line({ event: "end", reason, messages });
  process.exit(0);
}

function connect() {
  if (Date.now() - t0 > limitMs) return end("no server");
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]);
  let opened = false;
  ws.on("error", () => {
    if (!opened) setTimeout(connect, 50);
  });
  ws.on("open", () => {
    opened = true;
  });
  const client = new FoxgloveClient({ ws });
  let firstSample = null;
  client.on("serverInfo", (info) => {
    line({ event: "serverInfo", name: info.name, capabilities: info.capabilities });
    // the protocol: an empty list asks for every parameter
    client.getParameters([], "list");
    const names = new Set(steps.flatMap((s) => s.parameters.map((p) => p.name)));
    client.subscribeParameterUpdates([...names]);
  });
  client.on("advertise", (channels) => {
    for (const ch of channels) client.subscribe(ch.id);
  });
  client.on("message", ({ data }) => {
    messages += 1;
    try {
      const msg = JSON.parse(decoder.decode(data));
      if (typeof msg.t_s === "number") lastT = msg.t_s;
    } catch {
      // a message that is not JSON tells nothing of the clock
    }
    firstSample ??= Date.now();
    const since = Date.now() - firstSample;
    for (const step of steps) {
      if (step.sent || since < step.afterMs) continue;
      step.sent = true;
      const { id, parameters } = step;
      line({ event: "sent", op: "setParameters", id, parameters, t_s: lastT });
      client.setParameters(parameters, id);
      // and read back what the server holds after it
      client.getParameters(
        parameters.map((p) => p.name),
        id.replace("step", "after"),
      );
    }
  });
  client.on("parameterValues", ({ parameters, id }) => {
    line({ event: "parameterValues", id: id ?? null, parameters, t_s: lastT });
  });
  client.on("status", ({ level, message, id }) => {
    line({ event: "status", level, message, id: id ?? null, t_s: lastT });
  });
  client.on("close", () => {
    if (opened) end("server closed");
  });
}

setTimeout(() => end("time limit"), limitMs);
connect();
