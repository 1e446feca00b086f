openapi: 3.1.0
info:
  title: usd-xform
  description: |
    Validate and fix transforms in USD assets over HTTP: the `usd-xform` operations, each
    on one file sent as a multipart upload (field `file`, options as JSON in `options`) or
    named by a JSON body (`path` under the configured asset roots, plus the options).
    Every file is opened in a worker process with a timeout and a memory limit.
    The same operations run as jobs (`/v1/jobs`): queued, kept in a database across
    restarts, polled for progress, their results fetched later.
  license:
    name: Apache-2.0
    identifier: Apache-2.0
  version: 0.1.0
paths:
  /healthz:
    get:
      tags:
      - health
      summary: The server process is alive
      operationId: health-healthz
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
  /readyz:
    get:
      tags:
      - health
      summary: Workers are ready to take requests
      operationId: health-readyz
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
        '503':
          description: no worker is alive
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
  /metrics:
    get:
      tags:
      - health
      summary: Prometheus metrics
      operationId: health-metrics
      responses:
        '200':
          description: Successful Response
          content:
            text/plain:
              schema:
                type: string
  /v1/check:
    post:
      tags:
      - check
      summary: Check one file's transforms
      description: 'The findings of `usd-xform check --format json` (or SARIF with `format: sarif`) for
        an uploaded file or a file under the asset roots.  With `fix`, the fixes are applied and the fixed
        layer is returned (or written to `output.path`).'
      operationId: check-check
      parameters:
      - name: download
        in: query
        required: false
        schema:
          type: boolean
          description: answer with the fixed layer itself (needs fix)
          default: false
          title: Download
        description: answer with the fixed layer itself (needs fix)
      - name: format
        in: query
        required: false
        schema:
          enum:
          - json
          - html
          - text
          type: string
          description: '`html`: answer with the report as one self-contained HTML page (text/html); `text`:
            as `usd-xform check --format text` prints it (text/plain); a fixed layer must then go to `output.path`'
          default: json
          title: Format
        description: '`html`: answer with the report as one self-contained HTML page (text/html); `text`:
          as `usd-xform check --format text` prints it (text/plain); a fixed layer must then go to `output.path`'
      responses:
        '200':
          description: 'the report as JSON, or with `download=true` the resulting layer (Content-Disposition:
            attachment); with `format=html` the report page; with `format=text` the text report'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CheckResponse'
            model/vnd.usdz+zip:
              schema:
                type: string
                format: binary
            model/vnd.usda:
              schema:
                type: string
                format: binary
            model/vnd.usdc:
              schema:
                type: string
                format: binary
            model/vnd.usd:
              schema:
                type: string
                format: binary
            text/html:
              schema:
                type: string
            text/plain:
              schema:
                type: string
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CheckRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
                  description: a .usda/.usdc/.usdz/.usd file
                options:
                  type: string
                  description: 'JSON object: CheckOptions'
                  contentMediaType: application/json
            encoding:
              options:
                contentType: application/json
      security:
      - bearer: []
      - {}
  /v1/decompose:
    post:
      tags:
      - decompose
      summary: Decompose prims' local transforms
      description: 'The records of `usd-xform decompose --format json`: per prim, local and world matrices
        and the local matrix''s components.'
      operationId: decompose-decompose
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/DecomposeRequest'
          multipart/form-data:
            schema:
              properties:
                file:
                  type: string
                  format: binary
                  description: a .usda/.usdc/.usdz/.usd file
                options:
                  type: string
                  contentMediaType: application/json
                  description: 'JSON object: DecomposeOptions'
              type: object
              required:
              - file
            encoding:
              options:
                contentType: application/json
        required: true
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OperationResponse'
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      security:
      - bearer: []
      - {}
  /v1/diff:
    post:
      tags:
      - diff
      summary: What moved between two versions of an asset
      description: 'The report of `usd-xform diff OLD NEW --format json`: every prim, skeleton joint (bind,
        rest, animation) and PointInstancer instance whose world transform changed of its own (with `descendants`,
        what moved with it), at the default time and every time sample of either version; `restacked`
        op stacks as information.  `report.changed` is the command''s exit code 1.  With `format=html`,
        the report page (`X-Usd-Xform-Failed: true` when something changed).'
      operationId: diff-diff
      parameters:
      - name: format
        in: query
        required: false
        schema:
          enum:
          - json
          - html
          type: string
          description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
            of JSON; a layer produced must then go to `output.path`'
          default: json
          title: Format
        description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
          of JSON; a layer produced must then go to `output.path`'
      responses:
        '200':
          description: 'the report of `usd-xform diff --format json` in `report` (`file`: the old version);
            with `format=html` the report page'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OperationResponse'
            text/html:
              schema:
                type: string
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/DiffRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - old
              - new
              properties:
                old:
                  type: string
                  format: binary
                  description: the old version (.usda/.usdc/.usdz/.usd)
                new:
                  type: string
                  format: binary
                  description: the new version (.usda/.usdc/.usdz/.usd)
                options:
                  type: string
                  description: 'JSON object: DiffOptions'
                  contentMediaType: application/json
            encoding:
              options:
                contentType: application/json
      security:
      - bearer: []
      - {}
  /v1/jobs:
    post:
      tags:
      - jobs
      summary: Queue an operation as a job
      description: 'The operation (`check`, `mirror`, `rewrite`, `decompose`, `diff`) with its input and
        options, as JSON (`operation`, `path` under the asset roots, `options`; for `check` the path may
        be a directory: every USD file below it) or as a multipart form (`operation`, `file`, `options`);
        a `diff` names its two versions in `old` and `new` instead (paths, or the form''s two files).
        Answers 202 with the job and `Location: /v1/jobs/{id}`; the job runs in a worker under USD_XFORM_JOB_TIMEOUT
        (per file) and survives a restart of the service.'
      operationId: jobs-submit_job
      responses:
        '202':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '429':
          description: the token has USD_XFORM_MAX_JOBS_PER_TOKEN unfinished jobs
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/JobRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - operation
              - file
              properties:
                operation:
                  type: string
                  enum:
                  - check
                  - mirror
                  - rewrite
                  - decompose
                  - diff
                  description: the operation to run
                file:
                  type: string
                  format: binary
                  description: a .usda/.usdc/.usdz/.usd file
                options:
                  type: string
                  description: 'JSON object: the operation''s options (CheckOptions, MirrorOptions, RewriteOptions,
                    DecomposeOptions or DiffOptions)'
                  contentMediaType: application/json
            encoding:
              options:
                contentType: application/json
      security:
      - bearer: []
      - {}
    get:
      tags:
      - jobs
      summary: List the caller's jobs
      operationId: jobs-list_jobs
      parameters:
      - name: limit
        in: query
        required: false
        schema:
          type: integer
          maximum: 1000
          minimum: 1
          description: at most this many, newest first
          default: 100
          title: Limit
        description: at most this many, newest first
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobList'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
      security:
      - bearer: []
      - {}
  /v1/jobs/{job_id}:
    get:
      tags:
      - jobs
      summary: A job's state, progress and timestamps
      operationId: jobs-get_job
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
          title: Job Id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '404':
          description: no such job for this token (never created, removed or expired)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
      security:
      - bearer: []
      - {}
    delete:
      tags:
      - jobs
      summary: Cancel a job, or remove a finished one
      description: 'A queued or running job is cancelled (a running one''s worker is stopped) and its
        files removed; the answer is the job, now `cancelled` (kept, without its files, until it expires).  A
        finished job is removed with its result: 204.'
      operationId: jobs-delete_job
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
          title: Job Id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '404':
          description: no such job for this token (never created, removed or expired)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '204':
          description: the finished job and its result were removed
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
      security:
      - bearer: []
      - {}
  /v1/jobs/{job_id}/result:
    get:
      tags:
      - jobs
      summary: A finished job's answer
      description: 'What the synchronous endpoint answers: the report as JSON, with the resulting layer
        inline as base64 (or, with `download=true`, the layer itself; or its `output.path`).  409 while
        the job is queued or running, or once cancelled; a failed job answers its error and status.'
      operationId: jobs-get_job_result
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
          title: Job Id
      - name: download
        in: query
        required: false
        schema:
          type: boolean
          description: answer with the resulting layer itself
          default: false
          title: Download
        description: answer with the resulting layer itself
      responses:
        '200':
          description: the answer (check adds `failed`), or with `download=true` the layer
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OperationResponse'
            model/vnd.usdz+zip:
              schema:
                type: string
                format: binary
            model/vnd.usda:
              schema:
                type: string
                format: binary
            model/vnd.usdc:
              schema:
                type: string
                format: binary
            model/vnd.usd:
              schema:
                type: string
                format: binary
        '404':
          description: no such job for this token (never created, removed or expired)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '409':
          description: the job is queued, running or cancelled
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: the result was larger than USD_XFORM_MAX_RESULT_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
      security:
      - bearer: []
      - {}
  /v1/mirror:
    post:
      tags:
      - mirror
      summary: Mirror left/right joints of a skeleton or an Xform hierarchy
      description: 'The report of `usd-xform mirror --format json` (pairs, plane, mode, the change per
        pair) and the mirrored layer: returned (base64, or the body itself with `download=true`) or written
        to `output.path`.  With `dry_run`, only the measurements.'
      operationId: mirror-mirror
      parameters:
      - name: download
        in: query
        required: false
        schema:
          type: boolean
          description: answer with the mirrored layer itself
          default: false
          title: Download
        description: answer with the mirrored layer itself
      - name: format
        in: query
        required: false
        schema:
          enum:
          - json
          - html
          type: string
          description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
            of JSON; a layer produced must then go to `output.path`'
          default: json
          title: Format
        description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
          of JSON; a layer produced must then go to `output.path`'
      responses:
        '200':
          description: 'the report as JSON, or with `download=true` the resulting layer (Content-Disposition:
            attachment); with `format=html` the report page'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OperationResponse'
            model/vnd.usdz+zip:
              schema:
                type: string
                format: binary
            model/vnd.usda:
              schema:
                type: string
                format: binary
            model/vnd.usdc:
              schema:
                type: string
                format: binary
            model/vnd.usd:
              schema:
                type: string
                format: binary
            text/html:
              schema:
                type: string
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/MirrorRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
                  description: a .usda/.usdc/.usdz/.usd file
                options:
                  type: string
                  description: 'JSON object: MirrorOptions'
                  contentMediaType: application/json
            encoding:
              options:
                contentType: application/json
      security:
      - bearer: []
      - {}
  /v1/rewrite:
    post:
      tags:
      - rewrite
      summary: Rewrite prims onto world-space targets
      description: 'The report of `usd-xform rewrite --format json` (per target: old and new local, op
        form, residual world error) and the rewritten layer: returned (base64, or the body itself with
        `download=true`) or written to `output.path`.'
      operationId: rewrite-rewrite
      parameters:
      - name: download
        in: query
        required: false
        schema:
          type: boolean
          description: answer with the rewritten layer itself
          default: false
          title: Download
        description: answer with the rewritten layer itself
      - name: format
        in: query
        required: false
        schema:
          enum:
          - json
          - html
          type: string
          description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
            of JSON; a layer produced must then go to `output.path`'
          default: json
          title: Format
        description: '`html`: answer with the report as one self-contained HTML page (text/html) instead
          of JSON; a layer produced must then go to `output.path`'
      responses:
        '200':
          description: 'the report as JSON, or with `download=true` the resulting layer (Content-Disposition:
            attachment); with `format=html` the report page'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OperationResponse'
            model/vnd.usdz+zip:
              schema:
                type: string
                format: binary
            model/vnd.usda:
              schema:
                type: string
                format: binary
            model/vnd.usdc:
              schema:
                type: string
                format: binary
            model/vnd.usd:
              schema:
                type: string
                format: binary
            text/html:
              schema:
                type: string
        '400':
          description: options that do not make sense together
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: missing or invalid bearer token (when USD_XFORM_TOKENS is set)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '403':
          description: a path, or a dependency of the input, outside the asset roots / the upload
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '404':
          description: no such file under the asset roots
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: upload larger than USD_XFORM_MAX_UPLOAD_BYTES, JSON larger than USD_XFORM_MAX_JSON_BYTES
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: not a USD file, or neither multipart nor JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: unreadable or malformed input, a missing field, a worker that crashed on the input
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: every worker busy and the queue full
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '504':
          description: the request ran past its timeout (its worker was replaced)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RewriteRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
                  description: a .usda/.usdc/.usdz/.usd file
                options:
                  type: string
                  description: 'JSON object: RewriteOptions'
                  contentMediaType: application/json
            encoding:
              options:
                contentType: application/json
      security:
      - bearer: []
      - {}
  /v1/rules:
    get:
      tags:
      - rules
      summary: List the check rules
      operationId: rules-list_rules
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                items:
                  $ref: '#/components/schemas/RuleInfo'
                type: array
                title: Response Rules-List Rules
      security:
      - bearer: []
      - {}
components:
  schemas:
    CheckResponse:
      properties:
        file:
          type: string
          title: File
          description: the input as the client named it
        report:
          title: Report
          description: the same JSON as the CLI's --format json (or SARIF for check format=sarif)
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputFile'
          - type: 'null'
        failed:
          type: boolean
          title: Failed
          description: a finding is at or above fail_on
      type: object
      required:
      - file
      - report
      - failed
      title: CheckResponse
    ErrorBody:
      properties:
        detail:
          type: string
          title: Detail
          description: one line naming what went wrong and where
        error:
          type: string
          title: Error
          description: kind of error, e.g. InputError, PathRefused, JobTimeout
        not_opened:
          anyOf:
          - items:
              additionalProperties:
                type: string
              type: object
            type: array
          - type: 'null'
          title: Not Opened
          description: dependencies outside the allowed roots that were not opened
      type: object
      required:
      - detail
      - error
      title: ErrorBody
      description: The body of every 4xx/5xx answer.
    HTTPValidationError:
      properties:
        detail:
          items:
            $ref: '#/components/schemas/ValidationError'
          type: array
          title: Detail
      type: object
      title: HTTPValidationError
    Health:
      properties:
        status:
          type: string
          const: ok
          title: Status
          default: ok
        version:
          type: string
          title: Version
      type: object
      required:
      - version
      title: Health
    Job:
      properties:
        id:
          type: string
          title: Id
        operation:
          type: string
          enum:
          - check
          - mirror
          - rewrite
          - decompose
          - diff
          title: Operation
        file:
          type: string
          title: File
          description: the input as the client named it (upload name or path)
        state:
          type: string
          enum:
          - queued
          - running
          - succeeded
          - failed
          - cancelled
          title: State
        progress:
          $ref: '#/components/schemas/JobProgress'
        created:
          type: string
          format: date-time
          title: Created
        started:
          anyOf:
          - type: string
            format: date-time
          - type: 'null'
          title: Started
          description: when it last started running (a job interrupted by a restart runs again)
        finished:
          anyOf:
          - type: string
            format: date-time
          - type: 'null'
          title: Finished
        expires:
          anyOf:
          - type: string
            format: date-time
          - type: 'null'
          title: Expires
          description: when a finished job and its result are removed (USD_XFORM_JOB_TTL)
        attempts:
          type: integer
          title: Attempts
          description: times it was started
        error:
          anyOf:
          - $ref: '#/components/schemas/JobFailure'
          - type: 'null'
          description: why it failed (state failed)
        result:
          anyOf:
          - type: string
          - type: 'null'
          title: Result
          description: where its result is (state succeeded)
      type: object
      required:
      - id
      - operation
      - file
      - state
      - progress
      - created
      - started
      - finished
      - expires
      - attempts
      title: Job
      description: 'A job: what it runs, where it is, and when.'
    JobFailure:
      properties:
        status:
          type: integer
          title: Status
          description: the HTTP status of the failure (422 unreadable input, 504 timeout, 413 result too
            large, ...)
        error:
          type: string
          title: Error
          description: kind of error, e.g. InputError, JobTimeout, ResultTooLarge
        detail:
          type: string
          title: Detail
          description: one line naming what went wrong and where
      type: object
      required:
      - status
      - error
      - detail
      title: JobFailure
      description: 'Why a job failed: what the synchronous endpoint would have answered.'
    JobList:
      properties:
        jobs:
          items:
            $ref: '#/components/schemas/Job'
          type: array
          title: Jobs
      type: object
      required:
      - jobs
      title: JobList
      description: The caller's jobs, newest first.
    JobProgress:
      properties:
        done:
          type: integer
          title: Done
        total:
          anyOf:
          - type: integer
          - type: 'null'
          title: Total
          description: null until known (a directory is being listed)
        unit:
          type: string
          const: files
          title: Unit
          default: files
      type: object
      required:
      - done
      - total
      title: JobProgress
      description: 'How far a job is: files done of the total (a directory check), else 0 or 1 of 1.'
    OperationResponse:
      properties:
        file:
          type: string
          title: File
          description: the input as the client named it
        report:
          title: Report
          description: the same JSON as the CLI's --format json (or SARIF for check format=sarif)
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputFile'
          - type: 'null'
      type: object
      required:
      - file
      - report
      title: OperationResponse
      description: 'The answer of an operation: the CLI''s JSON report, and the resulting layer if any.'
    OutputFile:
      properties:
        filename:
          type: string
          title: Filename
        format:
          $ref: '#/components/schemas/OutputFormat'
        mode:
          type: string
          enum:
          - output
          - overlay
          title: Mode
        size:
          type: integer
          title: Size
          description: bytes
        sha256:
          type: string
          title: Sha256
        path:
          anyOf:
          - type: string
          - type: 'null'
          title: Path
          description: where it was written (output.path requests)
        content_base64:
          anyOf:
          - type: string
          - type: 'null'
          title: Content Base64
          description: the file, base64 (inline answers)
      type: object
      required:
      - filename
      - format
      - mode
      - size
      - sha256
      title: OutputFile
      description: 'A resulting layer: returned inline (base64) or written under the asset roots.'
    OutputFormat:
      description: Encoding of a resulting layer.
      enum:
      - usda
      - usdc
      - usdz
      - usd
      title: OutputFormat
      type: string
    Readiness:
      properties:
        ready:
          type: boolean
          title: Ready
        workers:
          type: integer
          title: Workers
          description: configured worker processes
        alive:
          type: integer
          title: Alive
        busy:
          type: integer
          title: Busy
        waiting:
          type: integer
          title: Waiting
          description: requests queued for a worker
        restarts:
          additionalProperties:
            type: integer
          type: object
          title: Restarts
          description: workers replaced, per reason (crash, timeout, memory, exit, cancel)
      type: object
      required:
      - ready
      - workers
      - alive
      - busy
      - waiting
      - restarts
      title: Readiness
    RuleInfo:
      properties:
        code:
          type: string
          title: Code
        slug:
          type: string
          title: Slug
        severity:
          type: string
          title: Severity
        summary:
          type: string
          title: Summary
        default:
          type: boolean
          title: Default
          description: in the default selection (runs without `select`)
      additionalProperties: true
      type: object
      required:
      - code
      - slug
      - severity
      - summary
      - default
      title: RuleInfo
      description: One rule of the registry (``usd-xform rules --format json``).
    ValidationError:
      properties:
        loc:
          items:
            anyOf:
            - type: string
            - type: integer
          type: array
          title: Location
        msg:
          type: string
          title: Message
        type:
          type: string
          title: Error Type
        input:
          title: Input
        ctx:
          type: object
          title: Context
      type: object
      required:
      - loc
      - msg
      - type
      title: ValidationError
    CheckOptions:
      additionalProperties: false
      description: The ``usd-xform check`` flags.
      examples:
      - fail_on: warning
        select:
        - sheared-local
        - XF003
      properties:
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        select:
          anyOf:
          - items:
              type: string
            type: array
          - type: 'null'
          default: null
          description: 'rule slugs or codes to run, ALL for every rule (default: the default selection,
            the rules whose `default` is true in GET /v1/rules)'
          title: Select
        extend_select:
          description: rule slugs or codes added to the selection
          items:
            type: string
          title: Extend Select
          type: array
        ignore:
          description: rule slugs or codes to skip
          items:
            type: string
          title: Ignore
          type: array
        shear_tolerance:
          default: 0.001
          description: degrees
          minimum: 0
          title: Shear Tolerance
          type: number
        singular_tolerance:
          default: 1.0e-09
          minimum: 0
          title: Singular Tolerance
          type: number
        quaternion_tolerance:
          default: 0.0001
          minimum: 0
          title: Quaternion Tolerance
          type: number
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: 'check only this time code (default: every sample)'
          title: Time
        fail_on:
          default: error
          description: severity from which `failed` is true
          enum:
          - error
          - warning
          - info
          - never
          title: Fail On
          type: string
        format:
          default: json
          description: shape of `report`
          enum:
          - json
          - sarif
          title: Format
          type: string
        fix:
          default: none
          description: apply the safe fixes (or also the unsafe ones) and return the fixed layer
          enum:
          - none
          - safe
          - unsafe
          title: Fix
          type: string
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: where the fixed layer goes (with fix)
      title: CheckOptions
      type: object
    CheckRequest:
      additionalProperties: false
      description: '``POST /v1/check`` as JSON.'
      examples:
      - path: assets/rig.usda
        select:
        - sheared-world
      properties:
        path:
          description: relative to an asset root, or absolute under one
          examples:
          - assets/rig.usda
          title: Path
          type: string
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        select:
          anyOf:
          - items:
              type: string
            type: array
          - type: 'null'
          default: null
          description: 'rule slugs or codes to run, ALL for every rule (default: the default selection,
            the rules whose `default` is true in GET /v1/rules)'
          title: Select
        extend_select:
          description: rule slugs or codes added to the selection
          items:
            type: string
          title: Extend Select
          type: array
        ignore:
          description: rule slugs or codes to skip
          items:
            type: string
          title: Ignore
          type: array
        shear_tolerance:
          default: 0.001
          description: degrees
          minimum: 0
          title: Shear Tolerance
          type: number
        singular_tolerance:
          default: 1.0e-09
          minimum: 0
          title: Singular Tolerance
          type: number
        quaternion_tolerance:
          default: 0.0001
          minimum: 0
          title: Quaternion Tolerance
          type: number
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: 'check only this time code (default: every sample)'
          title: Time
        fail_on:
          default: error
          description: severity from which `failed` is true
          enum:
          - error
          - warning
          - info
          - never
          title: Fail On
          type: string
        format:
          default: json
          description: shape of `report`
          enum:
          - json
          - sarif
          title: Format
          type: string
        fix:
          default: none
          description: apply the safe fixes (or also the unsafe ones) and return the fixed layer
          enum:
          - none
          - safe
          - unsafe
          title: Fix
          type: string
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: where the fixed layer goes (with fix)
      required:
      - path
      title: CheckRequest
      type: object
    DecomposeOptions:
      additionalProperties: false
      description: The ``usd-xform decompose`` flags.
      examples:
      - order: ZXY
        prims:
        - /Rig/Hips
        time: 12
      properties:
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        prims:
          anyOf:
          - items:
              type: string
            type: array
          - type: 'null'
          default: null
          description: 'prim paths to report (default: every Xformable)'
          title: Prims
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: 'time code (default: the default time)'
          title: Time
        order:
          anyOf:
          - $ref: '#/components/schemas/RotationOrder'
          - type: 'null'
          default: null
          description: 'euler order of `rotate` (default: the prim''s own)'
      title: DecomposeOptions
      type: object
    DecomposeRequest:
      additionalProperties: false
      description: '``POST /v1/decompose`` as JSON.'
      examples:
      - path: assets/rig.usda
      properties:
        path:
          description: relative to an asset root, or absolute under one
          examples:
          - assets/rig.usda
          title: Path
          type: string
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        prims:
          anyOf:
          - items:
              type: string
            type: array
          - type: 'null'
          default: null
          description: 'prim paths to report (default: every Xformable)'
          title: Prims
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: 'time code (default: the default time)'
          title: Time
        order:
          anyOf:
          - $ref: '#/components/schemas/RotationOrder'
          - type: 'null'
          default: null
          description: 'euler order of `rotate` (default: the prim''s own)'
      required:
      - path
      title: DecomposeRequest
      type: object
    JobRequest:
      additionalProperties: false
      description: |-
        ``POST /v1/jobs`` as JSON: an operation on a file under the asset roots (for
        ``check``, also a directory: every USD file below it); ``diff`` names its two files
        in ``old`` and ``new`` instead of ``path``.
      examples:
      - operation: check
        options:
          fail_on: warning
        path: library/props
      - operation: mirror
        options:
          output:
            path: assets/rig.mirrored.usda
        path: assets/rig.usda
      - new: assets/rig.v2.usda
        old: assets/rig.v1.usda
        operation: diff
      properties:
        path:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: the input, relative to an asset root or absolute under one (every operation but
            diff)
          examples:
          - assets/rig.usda
          title: Path
        old:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: 'diff: the old version'
          title: Old
        new:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: 'diff: the new version'
          title: New
        operation:
          description: 'what to run: the synchronous endpoint of that name'
          enum:
          - check
          - mirror
          - rewrite
          - decompose
          - diff
          title: Operation
          type: string
        options:
          additionalProperties: true
          anyOf:
          - $ref: '#/components/schemas/CheckOptions'
          - $ref: '#/components/schemas/MirrorOptions'
          - $ref: '#/components/schemas/RewriteOptions'
          - $ref: '#/components/schemas/DecomposeOptions'
          - $ref: '#/components/schemas/DiffOptions'
          description: the operation's options, as the synchronous endpoint takes them (without `path`)
          title: Options
          type: object
      required:
      - operation
      title: JobRequest
      type: object
    MirrorOptions:
      additionalProperties: false
      description: |-
        The ``usd-xform mirror`` flags (fields of :class:`usd_xform.mirror.api.MirrorOptions`;
        a tolerance left null takes the library's default).
      examples:
      - mode: behavior
        plane: yz
        source: left
      - plane: xz
        root: /Robot
      properties:
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        plane:
          default: auto
          description: 'mirror plane (yz: normal X), or auto: fitted'
          enum:
          - yz
          - xz
          - xy
          - auto
          title: Plane
          type: string
        offset:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: plane position along its normal (default 0, or fitted)
          title: Offset
        mode:
          default: auto
          description: 'mirror convention, or auto: the one the rig''s pairs follow'
          enum:
          - behavior
          - orientation
          - symmetric
          - reflection
          - auto
          title: Mode
          type: string
        source:
          default: left
          description: the side copied onto the other (--from)
          enum:
          - left
          - right
          title: Source
          type: string
        swap:
          default: false
          description: exchange both sides (flip a pose) instead
          title: Swap
          type: boolean
        skeleton:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: mirror only this UsdSkel Skeleton prim
          title: Skeleton
        root:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: mirror the Xform hierarchy below this prim, in its space
          title: Root
        pair_patterns:
          description: extra LEFT=RIGHT side tokens or pattern names
          items:
            type: string
          title: Pair Patterns
          type: array
        builtin_patterns:
          default: true
          description: also use the built-in naming conventions
          title: Builtin Patterns
          type: boolean
        geometric:
          default: true
          description: pair what names leave out by mirrored position
          title: Geometric
          type: boolean
        position_tolerance:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: geometric pairing tolerance, fraction of the rig size
          title: Position Tolerance
        angle_tolerance:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: degrees within which a pair follows a mode
          title: Angle Tolerance
        min_fit_fraction:
          anyOf:
          - exclusiveMinimum: 0
            maximum: 1
            type: number
          - type: 'null'
          default: null
          description: fraction of pairs a mode must fit for auto
          title: Min Fit Fraction
        ops:
          default: preserve
          description: how Xform op stacks are authored
          enum:
          - preserve
          - common
          - matrix
          title: Ops
          type: string
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: time at which Xform rigs are measured (default value)
          title: Time
        dry_run:
          default: false
          description: only measure (pairs, plane, every mode's fit); write nothing
          title: Dry Run
          type: boolean
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: 'where the mirrored layer goes (default: returned)'
      title: MirrorOptions
      type: object
    MirrorRequest:
      additionalProperties: false
      description: '``POST /v1/mirror`` as JSON.'
      examples:
      - mode: auto
        output:
          format: usdc
        path: assets/rig.usda
      properties:
        path:
          description: relative to an asset root, or absolute under one
          examples:
          - assets/rig.usda
          title: Path
          type: string
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        plane:
          default: auto
          description: 'mirror plane (yz: normal X), or auto: fitted'
          enum:
          - yz
          - xz
          - xy
          - auto
          title: Plane
          type: string
        offset:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: plane position along its normal (default 0, or fitted)
          title: Offset
        mode:
          default: auto
          description: 'mirror convention, or auto: the one the rig''s pairs follow'
          enum:
          - behavior
          - orientation
          - symmetric
          - reflection
          - auto
          title: Mode
          type: string
        source:
          default: left
          description: the side copied onto the other (--from)
          enum:
          - left
          - right
          title: Source
          type: string
        swap:
          default: false
          description: exchange both sides (flip a pose) instead
          title: Swap
          type: boolean
        skeleton:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: mirror only this UsdSkel Skeleton prim
          title: Skeleton
        root:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: mirror the Xform hierarchy below this prim, in its space
          title: Root
        pair_patterns:
          description: extra LEFT=RIGHT side tokens or pattern names
          items:
            type: string
          title: Pair Patterns
          type: array
        builtin_patterns:
          default: true
          description: also use the built-in naming conventions
          title: Builtin Patterns
          type: boolean
        geometric:
          default: true
          description: pair what names leave out by mirrored position
          title: Geometric
          type: boolean
        position_tolerance:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: geometric pairing tolerance, fraction of the rig size
          title: Position Tolerance
        angle_tolerance:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: degrees within which a pair follows a mode
          title: Angle Tolerance
        min_fit_fraction:
          anyOf:
          - exclusiveMinimum: 0
            maximum: 1
            type: number
          - type: 'null'
          default: null
          description: fraction of pairs a mode must fit for auto
          title: Min Fit Fraction
        ops:
          default: preserve
          description: how Xform op stacks are authored
          enum:
          - preserve
          - common
          - matrix
          title: Ops
          type: string
        time:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: time at which Xform rigs are measured (default value)
          title: Time
        dry_run:
          default: false
          description: only measure (pairs, plane, every mode's fit); write nothing
          title: Dry Run
          type: boolean
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: 'where the mirrored layer goes (default: returned)'
      required:
      - path
      title: MirrorRequest
      type: object
    OutputSpec:
      additionalProperties: false
      description: Where and how the resulting layer goes.
      properties:
        format:
          anyOf:
          - $ref: '#/components/schemas/OutputFormat'
          - type: 'null'
          default: null
          description: 'usda, usdc or usdz; default: the input''s own (or output path''s extension)'
        mode:
          default: output
          description: 'output: the input with the edits in its root layer; overlay: only the edits, in
            a layer that sublayers the input (usda/usdc only)'
          enum:
          - output
          - overlay
          title: Mode
          type: string
        path:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: write the result atomically to this path under the asset roots instead of returning
            it
          examples:
          - shots/sh010/rig.fixed.usda
          title: Path
      title: OutputSpec
      type: object
    RewriteOptions:
      additionalProperties: false
      description: |-
        The ``usd-xform rewrite`` flags and the targets document (validated, in the
        worker, by :class:`usd_xform.rewrite.targets.TargetsSpec`).
      examples:
      - ops: preserve
        targets:
        - prim: /World/A
          world:
          - - 1
            - 0
            - 0
            - 0
          - - 0
            - 1
            - 0
            - 0
          - - 0
            - 0
            - 1
            - 0
          - - 5
            - 0
            - 0
            - 1
        - match: /World/C
          prim: /World/B
        - aim:
            aim_axis: +X
            at: /World/E
            up:
              mode: scene
            up_axis: +Y
          prim: /World/D
      properties:
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        targets:
          description: each {prim, and exactly one of world (4x4 rows, row vectors) | match (a prim) |
            aim {at, aim_axis, up_axis, up}}, optionally its own time
          examples:
          - - prim: /World/A
              world:
              - - 1
                - 0
                - 0
                - 0
              - - 0
                - 1
                - 0
                - 0
              - - 0
                - 0
                - 1
                - 0
              - - 5
                - 0
                - 0
                - 1
            - match: /World/C
              prim: /World/B
            - aim:
                aim_axis: +X
                at: /World/E
                up:
                  mode: scene
                up_axis: +Y
              prim: /World/D
          items:
            additionalProperties: true
            type: object
          minItems: 1
          title: Targets
          type: array
        time:
          anyOf:
          - type: number
          - items:
              type: number
            type: array
          - const: all
            type: string
          - type: 'null'
          default: null
          description: 'default time of the targets: null (default time), a code, a list, or all'
          title: Time
        ops:
          default: preserve
          description: op form written
          enum:
          - preserve
          - common
          - matrix
          title: Ops
          type: string
        keep_children:
          default: false
          description: children keep their world transforms
          title: Keep Children
          type: boolean
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: 'where the rewritten layer goes (default: returned)'
      required:
      - targets
      title: RewriteOptions
      type: object
    RewriteRequest:
      additionalProperties: false
      description: '``POST /v1/rewrite`` as JSON.'
      examples:
      - output:
          path: layout/shot.placed.usda
        path: layout/shot.usda
        targets:
        - prim: /World/A
          world:
          - - 1
            - 0
            - 0
            - 0
          - - 0
            - 1
            - 0
            - 0
          - - 0
            - 0
            - 1
            - 0
          - - 5
            - 0
            - 0
            - 1
      properties:
        path:
          description: relative to an asset root, or absolute under one
          examples:
          - assets/rig.usda
          title: Path
          type: string
        timeout:
          anyOf:
          - exclusiveMinimum: 0
            type: number
          - type: 'null'
          default: null
          description: seconds this request may take in its worker (capped by the server's limit)
          title: Timeout
        targets:
          description: each {prim, and exactly one of world (4x4 rows, row vectors) | match (a prim) |
            aim {at, aim_axis, up_axis, up}}, optionally its own time
          examples:
          - - prim: /World/A
              world:
              - - 1
                - 0
                - 0
                - 0
              - - 0
                - 1
                - 0
                - 0
              - - 0
                - 0
                - 1
                - 0
              - - 5
                - 0
                - 0
                - 1
            - match: /World/C
              prim: /World/B
            - aim:
                aim_axis: +X
                at: /World/E
                up:
                  mode: scene
                up_axis: +Y
              prim: /World/D
          items:
            additionalProperties: true
            type: object
          minItems: 1
          title: Targets
          type: array
        time:
          anyOf:
          - type: number
          - items:
              type: number
            type: array
          - const: all
            type: string
          - type: 'null'
          default: null
          description: 'default time of the targets: null (default time), a code, a list, or all'
          title: Time
        ops:
          default: preserve
          description: op form written
          enum:
          - preserve
          - common
          - matrix
          title: Ops
          type: string
        keep_children:
          default: false
          description: children keep their world transforms
          title: Keep Children
          type: boolean
        output:
          anyOf:
          - $ref: '#/components/schemas/OutputSpec'
          - type: 'null'
          default: null
          description: 'where the rewritten layer goes (default: returned)'
      required:
      - path
      - targets
      title: RewriteRequest
      type: object
    RotationOrder:
      description: The six USD ``rotateABC`` orders; ``XYZ`` means ``Rx @ Ry @ Rz``.
      enum:
      - XYZ
      - XZY
      - YXZ
      - YZX
      - ZXY
      - ZYX
      title: RotationOrder
      type: string
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
