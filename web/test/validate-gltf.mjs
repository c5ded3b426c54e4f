// Runs the Khronos glTF validator (the reference implementation, from npm) over each .glb
// given: any error or warning fails, with the validator's messages. The files are written
// by the end-to-end test `gltf_plays_a_clip_followed_without_a_jump_like_its_take`.
import validator from 'gltf-validator';
import fs from 'fs';

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('validate-gltf: no .glb given (run `cargo test -p mograph-tests` first: it writes target/glb-check/)');
  process.exit(1);
}
let bad = 0;
for (const f of files) {
  const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)));
  const { numErrors, numWarnings, numInfos, messages } = r.issues;
  console.log(`validate-gltf: ${f}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos ` +
    `(validator ${validator.version()}; ${r.info?.animationCount ?? 0} animation, skins: ${r.info?.hasSkins ?? false})`);
  if (numErrors + numWarnings > 0) {
    bad += 1;
    for (const m of messages.filter((m) => m.severity <= 1)) {
      console.error(`  ${m.code} at ${m.pointer}: ${m.message}`);
    }
  }
}
process.exit(bad ? 1 : 0);
