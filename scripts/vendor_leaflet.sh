#!/usr/bin/env bash
# Vendor Leaflet's built files (BSD-2-Clause) for `drivelake review` from the npm registry's
# tarball, checked against its sha256: the review pages load nothing from a CDN.
set -euo pipefail
VERSION=1.9.4
SHA256=84c65a256e50657896f54c33bd857b6849ebe94c817803be818bf32a3dde0b77
DEST="$(cd "$(dirname "$0")/.." && pwd)/review/static/vendor/leaflet"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
npm pack "leaflet@$VERSION" --silent >/dev/null
echo "$SHA256  leaflet-$VERSION.tgz" | sha256sum --check --quiet
tar xzf "leaflet-$VERSION.tgz"
mkdir -p "$DEST"
cp package/dist/leaflet.js package/dist/leaflet.css package/LICENSE "$DEST/"
cat > "$DEST/SOURCE.md" <<MD
# Leaflet $VERSION

From the npm registry package \`leaflet@$VERSION\` (tarball sha256 \`$SHA256\`),
files \`dist/leaflet.js\`, \`dist/leaflet.css\` and \`LICENSE\` (BSD-2-Clause), unchanged.
Written by \`scripts/vendor_leaflet.sh\`; served by \`drivelake review\` from this folder.
MD
echo "vendored leaflet $VERSION -> $DEST"
