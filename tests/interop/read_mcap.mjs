// Reads an MCAP file with the TypeScript implementation (@mcap/core), independent of the SDK
// hapticfmu writes with, decodes ros1 messages with the libraries the Foxglove app decodes them
// with (@foxglove/rosmsg, @foxglove/rosmsg-serialization), and prints what it found as JSON for
// the test to compare.
import { McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg-serialization";
import { loadDecompressHandlers } from "@mcap/support";
import { FileHandleReadable } from "@mcap/nodejs";
import { open } from "node:fs/promises";

const handle = await open(process.argv[2], "r");
const stepNs = BigInt(process.argv[3] ?? "1000000");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});
const decoder = new TextDecoder();
const channels = {};
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  let decode = (data) => JSON.parse(decoder.decode(data));
  if (ch.messageEncoding === "ros1") {
    const ros1 = new MessageReader(parse(decoder.decode(schema.data)));
    decode = (data) => ({ ...ros1.readMessage(data) });
  } else if (ch.messageEncoding === "protobuf") {  // the 3D scene: its size is enough here
    decode = (data) => ({ bytes: data.length });
  }
  channels[id] = { topic: ch.topic, schema: schema?.name, schemaEncoding: schema?.encoding,
                   encoding: ch.messageEncoding, count: 0, first: null, last: null,
                   lastLogTime: null, timesOnSteps: true, sequenceCounts: true,
                   nondecreasing: true, decode };
}
let previous = -1n;
let globalOrder = true;
for await (const msg of reader.readMessages()) {
  const ch = channels[msg.channelId];
  const data = ch.decode(msg.data);
  if (ch.count === 0) ch.first = data;
  ch.last = data;
  if (ch.lastLogTime !== null && msg.logTime < BigInt(ch.lastLogTime)) ch.nondecreasing = false;
  if (msg.logTime < previous) globalOrder = false;
  previous = msg.logTime;
  ch.lastLogTime = msg.logTime.toString();
  if (ch.topic !== "/log" && msg.logTime % stepNs !== 0n) ch.timesOnSteps = false;
  if (msg.publishTime !== msg.logTime) ch.timesOnSteps = false;
  ch.count += 1;
  if (msg.sequence !== ch.count) ch.sequenceCounts = false;
}
const stats = reader.statistics;
console.log(JSON.stringify({
  library: reader.header.library,
  profile: reader.header.profile,
  channels: Object.values(channels).map(({ decode, ...ch }) => ch),
  messageCount: stats ? Number(stats.messageCount) : null,
  statisticsChannelCounts: stats ? Object.fromEntries(
    [...stats.channelMessageCounts].map(([k, v]) => [reader.channelsById.get(k).topic, Number(v)])) : null,
  chunkIndexes: reader.chunkIndexes.length,
  compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))],
  metadata: reader.metadataIndexes.map((m) => m.name),
  attachments: reader.attachmentIndexes.map((a) => a.name),
  globalOrder,
}));
await handle.close();
