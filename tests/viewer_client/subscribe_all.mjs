// A Foxglove client that subscribes to every channel the viewer advertises and reads until it is
// stopped: the load of tests/bench/lockstep_bench.cpp's viewer case.
//   node subscribe_all.mjs --url ws://127.0.0.1:PORT --ready FILE [--only TOPIC,TOPIC...]
// FILE is written once it has subscribed; on SIGTERM it prints how many messages it read.
import wsProtocol from "@foxglove/ws-protocol"; // CommonJS: no named exports under ESM
import WebSocket from "ws";
import { writeFileSync } from "node:fs";

const { FoxgloveClient } = wsProtocol;
const arg = (name) => (process.argv.includes(`--${name}`) ? process.argv[process.argv.indexOf(`--${name}`) + 1] : undefined);
const only = arg("only")?.split(",");
const ws = new WebSocket(arg("url"), [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let messages = 0;
let bytes = 0;
let subscribed = 0;
client.on("advertise", (channels) => {
  for (const c of channels) {
    if (only && !only.includes(c.topic)) continue;
    client.subscribe(c.id);
    ++subscribed;
  }
  writeFileSync(arg("ready"), `${subscribed}\n`);
});
client.on("message", ({ data }) => {
  ++messages;
  bytes += data.byteLength;
});
client.on("error", (e) => {
  console.error(`client error: ${e}`);
  process.exit(1);
});
process.on("SIGTERM", () => {
  console.log(JSON.stringify({ subscribed, messages, bytes }));
  process.exit(0);
});
