// Reads a run's MCAP with @mcap/core (chunk CRCs checked) and parses every channel the way
// Lichtblick's channel parser (packages/mcap-support, parseChannel) does for the two
// encodings pidexp writes: protobuf through protobufjs's Root.fromDescriptor of the
// schema's FileDescriptorSet, JSON by JSON.parse after its schema parsed. Prints the
// messages decoded per topic as JSON; exits non-zero on the first channel or message
// that does not parse.
const fs = require("fs/promises");
const { McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { loadDecompressHandlers } = require("@mcap/support");
const protobufjs = require("protobufjs");
const { FileDescriptorSet } = require("protobufjs/ext/descriptor");

function parser(channel, schema) {
  if (channel.messageEncoding === "json") {
    if (schema.encoding !== "jsonschema") throw new Error(`${channel.topic}: json without jsonschema`);
    const parsed = JSON.parse(new TextDecoder().decode(schema.data));
    if (typeof parsed !== "object" || parsed.type !== "object") {
      throw new Error(`${channel.topic}: schema is not an object schema`);
    }
    const decoder = new TextDecoder();
    return (data) => JSON.parse(decoder.decode(data));
  }
  if (channel.messageEncoding === "protobuf") {
    if (schema.encoding !== "protobuf") throw new Error(`${channel.topic}: protobuf without protobuf schema`);
    const root = protobufjs.Root.fromDescriptor(FileDescriptorSet.decode(schema.data));
    root.resolveAll();
    const type = root.lookupType(schema.name);
    return (data) => type.toObject(type.decode(data), { defaults: true });
  }
  throw new Error(`${channel.topic}: unsupported encoding ${channel.messageEncoding}`);
}

async function main(path) {
  const handle = await fs.open(path, "r");
  const reader = await McapIndexedReader.Initialize({
    readable: new FileHandleReadable(handle),
    decompressHandlers: await loadDecompressHandlers(),
  });
  const parsers = new Map();
  const counts = {};
  for (const [id, channel] of reader.channelsById) {
    parsers.set(id, parser(channel, reader.schemasById.get(channel.schemaId)));
    counts[channel.topic] = 0;
  }
  for await (const message of reader.readMessages({ validateCrcs: true })) {
    const channel = reader.channelsById.get(message.channelId);
    parsers.get(message.channelId)(message.data);
    counts[channel.topic] += 1;
  }
  await handle.close();
  console.log(JSON.stringify(counts));
}

main(process.argv[2]).catch((err) => {
  console.error(String(err));
  process.exit(1);
});
