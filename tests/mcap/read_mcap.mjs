// An independent reader of an MCAP recording, for the tests: Foxglove's @mcap/core (the
// reference TypeScript implementation) and @foxglove/rosmsg2-serialization (ROS 2 CDR), no
// echosight code. Zstd chunks are decompressed by Debian's `zstd` program.
//
// Usage: node read_mcap.mjs FILE [--indexed]
//   default: a streaming read front to back (what is left of a file cut short by a crash);
//   --indexed: McapIndexedReader through the summary, chunk and message indexes (a clean file).
// Prints one JSON object: {complete, messages: {topic: n}, first: {topic: decoded fields},
// schemas: {topic: name}, attachments: [names], metadata: [names], error}.
import { execFileSync } from "node:child_process";
import { openSync, readSync, fstatSync, readFileSync } from "node:fs";
import { McapStreamReader, McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const [file, mode] = process.argv.slice(2);
const decompressHandlers = {
  zstd: (buf, size) => {
    const out = execFileSync("zstd", ["-d", "-c", "-q"], { input: buf, maxBuffer: 1 << 30 });
    if (BigInt(out.length) !== size) throw new Error(`zstd: ${out.length} bytes, not ${size}`);
    return new Uint8Array(out.buffer, out.byteOffset, out.length);
  },
};
const result = { complete: false, messages: {}, first: {}, schemas: {}, attachments: [], metadata: [] };
const channels = new Map();
const schemas = new Map();
const readers = new Map();

function summarise(topic, schemaName, decoded) {
  if (schemaName === "sensor_msgs/msg/Image")
    return { stamp: decoded.header.stamp, width: decoded.width, height: decoded.height,
             encoding: decoded.encoding, step: decoded.step, bytes: decoded.data.length,
             sum: decoded.data.reduce((a, b) => a + b, 0) };
  if (schemaName === "geometry_msgs/msg/PoseStamped")
    return { stamp: decoded.header.stamp, frame_id: decoded.header.frame_id,
             position: decoded.pose.position, orientation: decoded.pose.orientation };
  if (schemaName === "sensor_msgs/msg/PointCloud2")
    return { width: decoded.width, point_step: decoded.point_step,
             fields: decoded.fields.map((f) => f.name), bytes: decoded.data.length };
  if (schemaName === "std_msgs/msg/String") return { json: JSON.parse(decoded.data) };
  if (schemaName === "ros2_socketcan_msgs/msg/FdFrame")
    return { stamp: decoded.header.stamp, id: decoded.id, len: decoded.len,
             bytes: decoded.data.length };
  return {};
}

function onMessage(channelId, data) {
  const ch = channels.get(channelId);
  if (!ch) throw new Error(`message on unknown channel ${channelId}`);
  result.messages[ch.topic] = (result.messages[ch.topic] ?? 0) + 1;
  if (!(ch.topic in result.first)) {
    const schema = schemas.get(ch.schemaId);
    if (!readers.has(ch.schemaId)) {
      const text = new TextDecoder().decode(schema.data);
      readers.set(ch.schemaId, new MessageReader(parse(text, { ros2: true })));
    }
    result.first[ch.topic] = summarise(ch.topic, schema.name, readers.get(ch.schemaId).readMessage(data));
    result.schemas[ch.topic] = schema.name;
  }
}

try {
  if (mode === "--indexed") {
    const fd = openSync(file, "r");
    const size = BigInt(fstatSync(fd).size);
    const readable = {
      size: async () => size,
      read: async (offset, length) => {
        const buf = new Uint8Array(Number(length));
        readSync(fd, buf, 0, Number(length), Number(offset));
        return buf;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    for (const [id, s] of reader.schemasById) schemas.set(id, s);
    for (const [id, c] of reader.channelsById) channels.set(id, c);
    for await (const m of reader.readMessages()) onMessage(m.channelId, m.data);
    for (const a of reader.attachmentIndexes) result.attachments.push(a.name);
    for (const m of reader.metadataIndexes) result.metadata.push(m.name);
    result.statistics_messages = Number(reader.statistics?.messageCount ?? -1);
    result.chunks = reader.chunkIndexes.length;
    result.complete = true;
  } else {
    const reader = new McapStreamReader({ decompressHandlers });
    reader.append(readFileSync(file));
    for (let r; (r = reader.nextRecord()); ) {
      if (r.type === "Schema") schemas.set(r.id, r);
      else if (r.type === "Channel") channels.set(r.id, r);
      else if (r.type === "Message") onMessage(r.channelId, r.data);
      else if (r.type === "Attachment") result.attachments.push(r.name);
      else if (r.type === "Metadata") result.metadata.push(r.name);
    }
    result.complete = reader.done();
  }
} catch (e) {
  result.error = String(e?.message ?? e);
}
console.log(JSON.stringify(result, (k, v) => (typeof v === "bigint" ? Number(v) : v)));
