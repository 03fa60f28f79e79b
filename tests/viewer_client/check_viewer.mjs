// Checks a running spikeservo_viewer with Foxglove's own protocol client (@foxglove/ws-protocol),
// during a real lockstep episode that this script starts with `spikeservo episode`.
//
//   node check_viewer.mjs --url ws://127.0.0.1:PORT --cli BUILD/bin/spikeservo --work DIR
//                         [--control allowed|refused] [--image WxH] [--steps N] [--save DIR]
//
// --save DIR keeps what the client received: DIR/camera.jpg (the last camera image, as sent) and
// DIR/view.json (the States, Commands, last scene and status messages), which
// deploy/foxglove/client_view.py draws.
// Prints one JSON line with what it saw and exits 0 when every check passed, 1 otherwise (each
// failure on stderr). tests/viewer_test.cpp runs it; docs/viewer.md explains the channels.
import wsProtocol from "@foxglove/ws-protocol"; // CommonJS: no named exports under ESM

import jpeg from "jpeg-js";
import WebSocket from "ws";
import { execFile } from "node:child_process";
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";

const { FoxgloveClient } = wsProtocol;

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith("--") ? [...acc, [a.slice(2), all[i + 1]]] : acc), []),
);
const url = args.url;
const cli = args.cli;
const work = args.work;
const control = args.control ?? "allowed";
const steps = Number(args.steps ?? 300);
const switchAfter = 60; // the client asks for the expert once it has seen this step
const [imageWidth, imageHeight] = (args.image ?? "640x480").split("x").map(Number);

const failures = [];
const check = (ok, what) => {
  if (!ok) failures.push(what);
  return ok;
};
const withTimeout = (promise, ms, what) =>
  Promise.race([promise, new Promise((_, reject) => setTimeout(() => reject(new Error(`timed out: ${what}`)), ms))]);
const decoder = new TextDecoder();

const wanted = {
  "/spikeservo/state": "spikeservo.msg.State",
  "/spikeservo/command": "spikeservo.msg.Command",
  "/spikeservo/features": "spikeservo.msg.Features",
  "/spikeservo/snn_telemetry": "spikeservo.msg.SnnTelemetry",
  "/spikeservo/episode_status": "spikeservo.msg.EpisodeStatus",
  "/spikeservo/source_switch": "spikeservo.msg.SourceSwitch",
  "/spikeservo/node_status": "spikeservo.msg.NodeStatus",
  "/spikeservo/camera_image": "foxglove.CompressedImage",
  "/spikeservo/scene": "foxglove.SceneUpdate",
  "/spikeservo/tf": "foxglove.FrameTransform",
};

function connect() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  return { ws, client: new FoxgloveClient({ ws }) };
}

// A second client that subscribes to everything and then never reads again.
function stalledClient() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  let subscribed = 0;
  client.on("advertise", (channels) => {
    for (const c of channels) client.subscribe(c.id);
    subscribed += channels.length;
    // Stop reading: the viewer's sends to this client back up in its socket and its queue.
    setTimeout(() => ws._socket?.pause(), 200);
  });
  return { ws, subscribed: () => subscribed };
}

function runEpisode() {
  const actions = join(work, "actions.csv");
  const rows = ["vx,vy,vz"];
  for (let k = 0; k < steps; ++k) rows.push("0.05,0,0"); // 1.2 m in 600 steps: never into the board
  writeFileSync(actions, rows.join("\n") + "\n");
  const record = join(work, "record.jsonl");
  return new Promise((resolve) => {
    execFile(
      cli,
      ["episode", "--actions", actions, "--steps", String(steps), "--seed", "7", "--record", record,
       "--set", "connect_timeout_s=30", "--set", "ack_timeout_s=30", "--set", "start_timeout_s=30"],
      { timeout: 120000 },
      (error, stdout, stderr) => {
        let summary = null;
        try {
          summary = JSON.parse(stdout.trim().split("\n").pop());
        } catch {
          failures.push(`spikeservo episode printed no summary: ${stderr}`);
        }
        const states = readFileSync(record, "utf8").trim().split("\n").map((l) => JSON.parse(l));
        resolve({ summary, states, code: error ? error.code : 0 });
      },
    );
  });
}

async function main() {
  const { ws, client } = connect();
  const serverInfo = new Promise((resolve) => client.on("serverInfo", resolve));
  const channels = new Map(); // topic -> channel
  const haveAll = new Promise((resolve) =>
    client.on("advertise", (list) => {
      for (const c of list) channels.set(c.topic, c);
      if (Object.keys(wanted).every((t) => channels.has(t))) resolve();
    }),
  );
  const statuses = [];
  client.on("status", (s) => statuses.push(s));
  client.on("error", (e) => failures.push(`client error: ${e}`));

  const info = await withTimeout(serverInfo, 30000, "serverInfo");
  check(ws.protocol === FoxgloveClient.SUPPORTED_SUBPROTOCOL, `subprotocol ${ws.protocol}`);
  check(info.capabilities.includes("clientPublish") === (control === "allowed"),
        `clientPublish capability ${JSON.stringify(info.capabilities)} with control ${control}`);
  await withTimeout(haveAll, 30000, `channels ${Object.keys(wanted).join(", ")}`);
  for (const [topic, schemaName] of Object.entries(wanted)) {
    const c = channels.get(topic);
    check(c.schemaName === schemaName, `${topic}: schema ${c.schemaName}, expected ${schemaName}`);
    check(c.encoding === "json" && c.schemaEncoding === "jsonschema", `${topic}: encoding ${c.encoding}/${c.schemaEncoding}`);
    let schema = null;
    try {
      schema = JSON.parse(c.schema);
    } catch {
      failures.push(`${topic}: schema is not JSON`);
    }
    check(schema?.type === "object", `${topic}: schema type ${schema?.type}`);
  }

  const byTopic = new Map();
  const subTopic = new Map();
  for (const [topic, c] of channels) {
    if (!(topic in wanted)) continue;
    subTopic.set(client.subscribe(c.id), topic);
    byTopic.set(topic, []);
  }
  let requestSwitch;
  const switchWanted = new Promise((resolve) => (requestSwitch = resolve));
  client.on("message", ({ subscriptionId, data }) => {
    const topic = subTopic.get(subscriptionId);
    const msg = JSON.parse(decoder.decode(data));
    byTopic.get(topic).push(msg);
    if (topic === "/spikeservo/state" && msg.step >= switchAfter) requestSwitch();
  });

  const stalled = stalledClient();
  const episode = runEpisode();

  // Mid-flight: ask for the expert, as `spikeservo select expert` would.
  await withTimeout(switchWanted, 60000, `a State of step ${switchAfter}`);
  const statusCountBefore = statuses.length;
  const channelId = client.advertise({ topic: "/spikeservo/source_select", encoding: "json", schemaName: "spikeservo.msg.SourceSelect" });
  client.sendMessage(channelId, new TextEncoder().encode(JSON.stringify({ source: "expert" })));

  const { summary, states, code } = await episode;
  // The terminal State and the answer to the selection may still be on their way.
  const deadline = Date.now() + 15000;
  while (Date.now() < deadline && !byTopic.get("/spikeservo/state").some((s) => s.terminal)) await new Promise((r) => setTimeout(r, 50));
  await new Promise((r) => setTimeout(r, 500));

  const seen = byTopic.get("/spikeservo/state");
  const record = new Map(states.map((s) => [s.step + (s.terminal ? 100000 : 0), s]));
  check(code === 0 && summary?.status === "completed", `the episode ${summary?.status} (exit ${code}): a stalled client must not stall it`);
  check(seen.length > 0, "no State arrived");
  let compared = 0;
  for (const s of seen) {
    if (s.episode_id !== summary?.episode) continue;
    const r = record.get(s.step + (s.terminal ? 100000 : 0));
    if (!r) continue;
    ++compared;
    check(JSON.stringify(s) === JSON.stringify(r), `State ${s.step}: viewer ${JSON.stringify(s)} != CLI record ${JSON.stringify(r)}`);
  }
  check(compared >= 2, `only ${compared} States compared with the CLI's record`);
  const terminal = seen.find((s) => s.terminal && s.episode_id === summary?.episode);
  check(terminal && JSON.stringify(terminal.p_W) === JSON.stringify(summary.final_pos_m),
        `terminal p_W ${JSON.stringify(terminal?.p_W)} != the CLI's final_pos_m ${JSON.stringify(summary?.final_pos_m)}`);

  const images = byTopic.get("/spikeservo/camera_image");
  if (check(images.length > 0, "no camera image arrived")) {
    const img = jpeg.decode(Buffer.from(images[images.length - 1].data, "base64"));
    check(img.width === imageWidth && img.height === imageHeight, `image ${img.width}x${img.height}, expected ${imageWidth}x${imageHeight}`);
  }
  const scene = byTopic.get("/spikeservo/scene");
  check(scene.length > 0 && scene[scene.length - 1].entities.length === 3, "no scene with board, vehicle and path");
  check(byTopic.get("/spikeservo/tf").length > 0, "no FrameTransform");
  check(byTopic.get("/spikeservo/episode_status").some((e) => e.event === "finished" && e.episode_id === summary?.episode),
        "no finished EpisodeStatus");

  const answers = statuses.slice(statusCountBefore).map((s) => s.message);
  let effectiveStep = null;
  if (control === "allowed") {
    const answer = statuses.slice(statusCountBefore).find((s) => /source external -> expert at step \d+/.test(s.message));
    if (check(answer, `no status saying where the switch took effect (got ${JSON.stringify(answers)})`)) {
      effectiveStep = Number(/at step (\d+)/.exec(answer.message)[1]);
      check(effectiveStep >= switchAfter && effectiveStep < steps, `switch at step ${effectiveStep}`);
      for (const s of states) {
        if (s.terminal) continue;
        const want = s.step < effectiveStep ? "external" : "expert";
        if (s.active_source !== want) {
          failures.push(`record State ${s.step}: active_source ${s.active_source}, expected ${want} (switch at ${effectiveStep})`);
          break;
        }
      }
      const sw = byTopic.get("/spikeservo/source_switch").find((m) => m.source === "expert");
      check(sw && sw.effective_step === effectiveStep && sw.previous_source === "external",
            `source_switch channel ${JSON.stringify(sw)} against step ${effectiveStep}`);
    }
  } else {
    check(answers.some((m) => m.includes("--allow-control")), `no refusal naming --allow-control (got ${JSON.stringify(answers)})`);
    check(states.every((s) => s.active_source === "external"), "a refused selection changed the source");
  }

  if (args.save) {
    if (images.length > 0) writeFileSync(join(args.save, "camera.jpg"), Buffer.from(images[images.length - 1].data, "base64"));
    writeFileSync(join(args.save, "view.json"), JSON.stringify({
      episode: summary?.episode, steps, effective_step: effectiveStep, statuses: answers,
      states: seen, commands: byTopic.get("/spikeservo/command"), scene: scene[scene.length - 1] ?? null,
    }));
  }
  console.log(JSON.stringify({
    states_seen: seen.length, compared, images: images.length, scenes: scene.length,
    effective_step: effectiveStep, statuses: answers, stalled_client_channels: stalled.subscribed(), failures,
  }));
  stalled.ws.terminate();
  ws.close();
  for (const f of failures) console.error(`FAIL: ${f}`);
  process.exit(failures.length === 0 ? 0 : 1);
}

main().catch((e) => {
  console.error(`FAIL: ${e.message}`);
  for (const f of failures) console.error(`FAIL: ${f}`);
  process.exit(1);
});
