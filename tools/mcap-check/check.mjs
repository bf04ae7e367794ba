// Independent reader of a finhil run.mcap (docs/records.md §run.mcap): Foxglove's own TypeScript libraries,
// not finhil's writer. Reads the file twice — indexed (McapIndexedReader: footer, summary, chunk indexes,
// message indexes; CRCs validated) and as a stream (McapStreamReader: every record in file order, data-section and
// chunk CRCs validated) — decodes every message (CDR with the channel's OMG IDL schema through
// @foxglove/omgidl-serialization, JSON through JSON.parse) and prints per-channel counts as JSON on stdout.
//   node check.mjs RUN.mcap        exit 0 = read and decoded, 1 = any error (message on stderr)
import { open, readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { decompress as zstdDecompress } from "fzstd";

// Chunk decompression (finhil writes zstd chunks when built with libzstd, else uncompressed ones).
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstdDecompress(buffer, new Uint8Array(Number(decompressedSize))),
};

const path = process.argv[2];
if (!path) {
  console.error("usage: node check.mjs RUN.mcap");
  process.exit(2);
}

function decoderFor(channel, schema) {
  if (channel.messageEncoding === "cdr") {
    if (!schema || schema.encoding !== "omgidl") throw new Error(`${channel.topic}: cdr without an omgidl schema`);
    const reader = new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data)));
    return (data) => reader.readMessage(data);
  }
  if (channel.messageEncoding === "json") {
    const td = new TextDecoder();
    return (data) => JSON.parse(td.decode(data));
  }
  throw new Error(`${channel.topic}: unexpected message encoding '${channel.messageEncoding}'`);
}

async function indexed() {
  const fh = await open(path, "r");
  try {
    const size = BigInt((await fh.stat()).size);
    const readable = {
      size: async () => size,
      read: async (offset, length) => {
        const buf = new Uint8Array(Number(length));
        const { bytesRead } = await fh.read(buf, 0, Number(length), Number(offset));
        if (bytesRead !== Number(length)) throw new Error(`short read at ${offset}`);
        return buf;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const channels = {};
    const decoders = new Map();
    for (const [id, ch] of reader.channelsById) {
      const schema = ch.schemaId ? reader.schemasById.get(ch.schemaId) : undefined;
      channels[ch.topic] = {
        count: 0,
        schema: schema ? schema.name : null,
        schema_encoding: schema ? schema.encoding : null,
        schema_bytes: schema ? schema.data.length : 0,
        message_encoding: ch.messageEncoding,
        metadata: Object.fromEntries(ch.metadata),
        first: null,
        last_log_time_ns: null,
      };
      decoders.set(id, decoderFor(ch, schema));
    }
    let lastTime = -1n;
    let ordered = true;
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const ch = reader.channelsById.get(m.channelId);
      const c = channels[ch.topic];
      const value = decoders.get(m.channelId)(m.data);  // throws on a message its schema cannot decode
      if (c.count === 0) c.first = value;
      c.count += 1;
      c.last_log_time_ns = m.logTime.toString();
      if (m.logTime < lastTime) ordered = false;
      lastTime = m.logTime;
    }
    const st = reader.statistics;
    const stats = st && {
      message_count: Number(st.messageCount),
      channel_count: st.channelCount,
      schema_count: st.schemaCount,
      chunk_count: st.chunkCount,
      channel_message_counts: Object.fromEntries(
        [...st.channelMessageCounts].map(([id, n]) => [reader.channelsById.get(id).topic, Number(n)])),
    };
    return { channels, statistics: stats, chunk_indexes: reader.chunkIndexes.length, log_time_ordered: ordered,
             library: reader.header.library, compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))] };
  } finally {
    await fh.close();
  }
}

function stream(bytes) {
  const r = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  r.append(bytes);
  const counts = {};
  let records = 0;
  for (let rec; (rec = r.nextRecord()); ) {
    records += 1;
    if (rec.type === "Message") counts[rec.channelId] = (counts[rec.channelId] ?? 0) + 1;
    if (rec.type === "DataEnd" && rec.dataSectionCrc === 0) throw new Error("DataEnd without a CRC");
  }
  if (!r.done()) throw new Error("stream reader: file not complete");
  return { records, messages: Object.values(counts).reduce((a, b) => a + b, 0) };
}

try {
  const out = await indexed();
  out.stream = stream(new Uint8Array(await readFile(path)));
  out.messages = Object.values(out.channels).reduce((a, c) => a + c.count, 0);
  const replacer = (_k, v) => (typeof v === "bigint" ? v.toString() : v);
  process.stdout.write(JSON.stringify(out, replacer, 1) + "\n");
} catch (e) {
  console.error(`mcap-check: ${path}: ${e.message ?? e}`);
  process.exit(1);
}
