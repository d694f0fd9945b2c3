# One shadecut frame as tiles: a RenderTile task per crop (the parameter space is Column x
# Row), then an Assemble step that joins them with `shadecut merge` and fails, naming them,
# when tiles are missing. The crops split the frame as farm/ray_render.py does (edges at
# k * width / columns), and the merged EXR has the bits of one whole-frame render.
#
# Locally:  openjd run farm/openjd/render-tiles.yaml -p Scene=$PWD/scenes/cornell.toml \
#             -p Output=$PWD/cornell.exr -p TileDir=$PWD/cornell-tiles -p Columns=3 -p Rows=2
# Deadline Cloud: README.md, "Rendering on a farm".
specificationVersion: jobtemplate-2023-09
name: "shadecut {{Param.Columns}}x{{Param.Rows}} tiles"
description: Renders a shadecut scene as tiles and merges them into one EXR.
parameterDefinitions:
  - name: Scene
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The scene file (its shaders, textures and meshes beside it, as it names them).
  - name: SceneDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: IN
    default: "."
    description: >-
      The folder holding everything the scene reads (`shadecut render SCENE --list-inputs`
      lists it), so that Deadline Cloud's job attachments send it to the workers.
  - name: Output
    type: PATH
    objectType: FILE
    dataFlow: OUT
    description: The merged EXR (a PNG preview is written beside it).
  - name: TileDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: Where the tiles are written; the Assemble step reads them from there.
  - name: Columns
    type: INT
    default: 3
    minValue: 1
  - name: Rows
    type: INT
    default: 2
    minValue: 1
  - name: RenderArgs
    type: STRING
    default: ""
    description: Extra `shadecut render` flags for every tile, as shell words (e.g. --spp 16 --set render.width=64).
  - name: Shadecut
    type: STRING
    default: shadecut
    description: The shadecut binary on the workers (a name on their PATH, or a path).
steps:
  - name: RenderTile
    parameterSpace:
      taskParameterDefinitions:
        - name: Column
          type: INT
          range: "1-{{Param.Columns}}"
        - name: Row
          type: INT
          range: "1-{{Param.Rows}}"
    script:
      actions:
        onRun:
          command: bash
          args: ["{{Task.File.Render}}"]
      embeddedFiles:
        - name: Render
          type: TEXT
          data: |
            set -euo pipefail
            shadecut='{{Param.Shadecut}}'
            render_args=({{Param.RenderArgs}})
            listing=$("$shadecut" render '{{Param.Scene}}' --list-inputs "${render_args[@]}")
            width=$(sed -n 's/.*"width":\([0-9]*\).*/\1/p' <<<"$listing")
            height=$(sed -n 's/.*"height":\([0-9]*\).*/\1/p' <<<"$listing")
            columns={{Param.Columns}} rows={{Param.Rows}} column={{Task.Param.Column}} row={{Task.Param.Row}}
            if (( columns > width || rows > height )); then
                echo "error: ${columns}x${rows} tiles do not fit a ${width}x${height} image" >&2
                exit 1
            fi
            # Crop edges as farm/ray_render.py's split_evenly: k * length / parts.
            x0=$(( (column - 1) * width / columns )) x1=$(( column * width / columns ))
            y0=$(( (row - 1) * height / rows )) y1=$(( row * height / rows ))
            mkdir -p '{{Param.TileDir}}'
            echo "tile column $column row $row: crop $x0,$y0,$x1,$y1"
            "$shadecut" render '{{Param.Scene}}' "${render_args[@]}" --crop "$x0,$y0,$x1,$y1" \
                -o '{{Param.TileDir}}'/"tile-c${column}-r${row}.exr"
  - name: Assemble
    dependencies:
      - dependsOn: RenderTile
    script:
      actions:
        onRun:
          command: bash
          args: ["{{Task.File.Assemble}}"]
      embeddedFiles:
        - name: Assemble
          type: TEXT
          data: |
            set -euo pipefail
            tiles=() missing=()
            for (( row = 1; row <= {{Param.Rows}}; row++ )); do
                for (( column = 1; column <= {{Param.Columns}}; column++ )); do
                    tile='{{Param.TileDir}}'/"tile-c${column}-r${row}.exr"
                    if [[ -f "$tile" ]]; then tiles+=("$tile"); else missing+=("column $column row $row ($tile)"); fi
                done
            done
            if (( ${#missing[@]} > 0 )); then
                printf 'error: missing tile: %s\n' "${missing[@]}" >&2
                exit 1
            fi
            '{{Param.Shadecut}}' merge "${tiles[@]}" -o '{{Param.Output}}'
            echo "merged ${#tiles[@]} tiles into {{Param.Output}}"
