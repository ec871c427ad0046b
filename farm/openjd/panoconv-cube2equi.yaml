# Open Job Description template: the way back — Gear VR cube strips (or face
# sets) of a frame sequence into equirects, frames in chunks as in panoconv.yaml.
#
#   openjd check farm/openjd/panoconv-cube2equi.yaml
#   openjd run farm/openjd/panoconv-cube2equi.yaml \
#       -p InputPattern=/out/shot_gearvr.####.jpg -p OutputPattern=/back/shot_TB.####.exr \
#       -p Frames=1001-1100 -p ChunkSize=10 -p Width=6144
#
# Each task runs `panoconv cube2equi IN OUT --frames <chunk>`. The strips' layout,
# stereo and face convention come from panoconv's own metadata (else names and
# shape, else gearvr), as in a one-frame call. See docs/farm.md.
specificationVersion: 'jobtemplate-2023-09'
extensions:
  - TASK_CHUNKING
name: panoconv cube2equi {{RawParam.InputPattern}}
parameterDefinitions:
  - name: InputPattern
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: >-
      Cube strips or face sets: a pattern such as shot_gearvr.####.jpg or
      shot.%04d.exr.
  - name: OutputPattern
    type: PATH
    objectType: FILE
    dataFlow: OUT
    description: >-
      Equirects, e.g. shot_TB.####.exr, or per-eye files shot_%V.####.exr.
  - name: Frames
    type: STRING
    default: "1-100"
    description: Frames to convert, an OpenJD range (1001-1100, 1001-1100:2, 1-3,5,7-20:2).
  - name: ChunkSize
    type: INT
    default: 10
    minValue: 1
    maxValue: 1000
    description: Frames per task (one panoconv process per chunk).
  - name: Jobs
    type: INT
    default: 0
    minValue: 0
    description: Frames converted at once in a task; 0 = the cores the task may use.
  - name: Width
    type: INT
    default: 6144
    minValue: 2
    description: >-
      Width of one output eye, even (4 × the face size: 6144 for 1536 faces;
      `panoconv info` on a strip says what keeps its resolution).
  - name: OutStereo
    type: STRING
    default: tb
    allowedValues: [tb, bt, lr, rl]
    description: Eye packing of stereo outputs (tb = left eye on top).
  - name: Interp
    type: STRING
    default: bilinear
    allowedValues: [nearest, bilinear, bicubic, lanczos]
  - name: Quality
    type: INT
    default: 95
    minValue: 1
    maxValue: 100
    description: JPEG quality (4:4:4 chroma).
  - name: Panoconv
    type: STRING
    default: panoconv
    description: The panoconv executable (a name on PATH or a full path).
steps:
  - name: Convert
    parameterSpace:
      taskParameterDefinitions:
        - name: Frame
          type: CHUNK[INT]
          range: "{{Param.Frames}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: NONCONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Param.Panoconv}}"
          args:
            - cube2equi
            - "{{Param.InputPattern}}"
            - "{{Param.OutputPattern}}"
            - --frames
            - "{{Task.Param.Frame}}"
            - --width
            - "{{Param.Width}}"
            - --out-stereo
            - "{{Param.OutStereo}}"
            - --interp
            - "{{Param.Interp}}"
            - --quality
            - "{{Param.Quality}}"
            - --jobs
            - "{{Param.Jobs}}"
            - --skip-bad-frames
            - --progress
            - openjd
          cancelation:
            mode: NOTIFY_THEN_TERMINATE
            notifyPeriodInSeconds: 30
