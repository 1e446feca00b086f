# usd-xform as a pre-commit hook (https://pre-commit.com).  pre-commit's `identify`
# knows no USD file types, hence the `files` pattern instead of `types`.  Each file is read in
# a worker process and stopped after 600 s (`args: [--timeout, "120"]` for less; --max-memory MB):
# a file on which usd-core hangs or crashes fails the hook with one line instead of stalling it.
- id: usd-xform-check
  name: usd-xform check
  description: "Check the transforms of USD assets (shear, reflections, singular scales, broken xformOp stacks, ...)"
  entry: usd-xform check
  language: python
  files: '\.(usd|usda|usdc|usdz)$'
  require_serial: false
  minimum_pre_commit_version: "3.0.0"
- id: usd-xform-fix
  name: usd-xform fix
  description: "Apply the safe usd-xform fixes in place (normalize orient quaternions, drop dangling xformOpOrder entries), then check"
  entry: usd-xform check
  args: [--fix, --in-place]
  language: python
  files: '\.(usd|usda|usdc|usdz)$'
  require_serial: false
  minimum_pre_commit_version: "3.0.0"
