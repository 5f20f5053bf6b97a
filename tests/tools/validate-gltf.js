// Validates a .glb with the Khronos glTF validator (npm `gltf-validator`, installed by
// .ci/setup-tests into target/test-tools); prints the report's issues as JSON.
const fs = require('fs');
const validator = require('gltf-validator');
const bytes = new Uint8Array(fs.readFileSync(process.argv[2]));
validator
  .validateBytes(bytes)
  .then((report) => console.log(JSON.stringify(report.issues)))
  .catch((e) => {
    console.error(e);
    process.exit(1);
  });
