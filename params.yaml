# orthobim parameters. One group per stage: the dvc.yaml stage of the same name reads it, and
# declares exactly the groups it reads, so changing a value reruns only what it affects.
# Method values are those of the paper's Table 14 (and Table 8 for the optimisers) unless a
# comment says otherwise. Lengths in metres, angles in degrees.

# Seed of every random choice outside the simulator (train/test split, sampling).
seed: 20241212

# Where work that splits (a building's storeys, in parse_spaces) runs: none (in the stage's
# process), local (a Dask cluster of this machine's cores, one single-threaded worker process
# each, or `workers` of them; started for the stage) or a running Dask scheduler's address
# (tcp://HOST:8786; its workers need this project installed). Below min_points points in all, or
# with one storey, the stage's own process does it: a cluster costs seconds to start. The
# results are the same bytes wherever they ran.
parallel:
  scheduler: local
  workers: 0
  min_points: 2000000

# Every scan the pipeline builds: `dvc repro` builds them all, `dvc repro <stage>@NAME` one.
# `orthobim add PATH --name NAME` adds an entry here and puts the scan in data/raw/NAME/.
#   unit_scale: multiply coordinates by this to get metres (0.001 for mm, 0.3048 for ft)
#   labels: none | s3dis (read S3DIS class ids from a `class`/label field into gt_class)
#           | navvis (object instances in that field: 0 structure, above 0 clutter)
datasets:
  demo: {unit_scale: 1.0, labels: none}
  train_1: {unit_scale: 1.0, labels: none}
  train_2: {unit_scale: 1.0, labels: none}
  train_3: {unit_scale: 1.0, labels: none}
  train_mobile: {unit_scale: 1.0, labels: none}
  train_no_ceiling: {unit_scale: 1.0, labels: none}
  train_cropped: {unit_scale: 1.0, labels: none}

# The scanner simulator: makes data/raw/NAME/ for every building listed here.
synthesize:
  layout:
    interior_wall_thickness: [0.10, 0.30]
    exterior_wall_thickness: [0.25, 0.45]
    ceiling_height: [2.6, 3.2]
    slab_thickness: 0.30
    plenum: 0.15              # gap between the highest ceiling and the slab above
    corridor_width: [1.6, 2.4]
    min_room_width: 2.5
    l_shape_probability: 0.3  # chance that two neighbouring rooms become one L-shaped room
    corridor_bend_probability: 0.35  # chance that a storey's corridor bends into an L at one end
    door_width: 0.9
    door_height: 2.1
    # Windows: holes through the exterior walls, glass not modelled (rays through them are lost);
    # their reveals are the only points that show an exterior wall's thickness. One size per wall,
    # evenly spaced, 0.3 m clear of wall faces and other openings, head >= 0.2 m below the ceiling.
    window_width: [1.0, 2.0]
    window_height: [1.2, 1.6]   # cut shorter where the head would come within 0.2 m of the ceiling
    window_sill: [0.8, 1.0]     # sill above the floor
    windows_per_metre: 0.25     # per metre of exterior wall, and one at least in each room's (0: no windows)
    entrance_doors: 2           # door_width x door_height doors in the ground floor corridor's exterior walls
    clutter_per_m2: 0.12      # desks, chairs, cabinets, bookshelves per square metre of floor
    wall_clutter_per_m: 0.0   # extra cabinets/bookshelves flush to the walls, per metre of room wall face
    open_plan: 0.0            # share of each storey's room-to-room walls left out (those rooms become one space)
    columns: 0                # free-standing box columns per storey, floor to ceiling, in rooms (reference: columns)
    column_size: [0.3, 0.6]   # side of a square column
    glass_walls: 0            # interior walls per storey that are glass: only rails and mullions return points
  scanner:
    angular_step: 0.6         # between rays, azimuth and elevation
    min_elevation: -60.0      # the tripod's blind cone below
    station_height: 1.5
    station_height_jitter: 0.1
    area_per_station: 30.0    # square metres of floor per scanner station
    max_range: 30.0
    range_noise: 0.004        # standard deviation along the ray
    grazing_cutoff: 0.12      # returns with |cos(incidence)| below this are mostly lost
    outlier_fraction: 0.002   # mixed-pixel returns scattered along their rays
    blobs: 3                  # far-away clusters (trees, cars seen through openings)
    blob_points: 400
    blob_distance: [25.0, 80.0]
    trajectory: tripod        # tripod (stations as above) or mobile (a path through every corridor and room)
    mobile_spacing: 0.05      # between a mobile scanner's positions along its path, one scan line each
    mobile_height: 1.2        # the mobile scanner's height above the floor
    mobile_line_step: 0.5     # between the rays of its line (a vertical circle, less the cone below min_elevation)
    mobile_turn: 7.0          # the line's plane turns this much about the vertical from one position to the next
    ceiling: full             # ceiling returns kept: full, partial (crop_fraction of the spaces lose theirs), none
    floor: full               # floor returns kept, likewise
    crop_fraction: 0.5        # share of the spaces a partial ceiling or floor crop takes
    crop_top: null            # height above each storey's floor above which all returns are cropped (null: none)
  # Each building may override any of the keys above for itself, e.g.
  #   bench_glass: {seed: 5, ..., layout: {glass_walls: 2}, scanner: {range_noise: 0.012, ceiling: none}}
  buildings:
    demo: {seed: 1, storeys: 2, rooms: 10, size: [28.0, 16.0], rotation: 0.0, offset: [0.0, 0.0, 0.0]}
    train_1: {seed: 101, storeys: 1, rooms: 8, size: [24.0, 14.0], rotation: 12.0, offset: [0.0, 0.0, 0.0]}
    train_2: {seed: 102, storeys: 1, rooms: 7, size: [20.0, 15.0], rotation: -35.0, offset: [0.0, 0.0, 0.0]}
    train_3: {seed: 103, storeys: 1, rooms: 9, size: [26.0, 13.0], rotation: 60.0, offset: [0.0, 0.0, 0.0]}
    # The spread real scans vary in, so the classifier learns more than full ceilings from tripods
    # (none of it drawn with a seed the robustness matrix uses):
    # a mobile scanner, half the ceilings cropped, no windows, columns, furniture along the walls;
    train_mobile: {seed: 104, storeys: 2, rooms: 6, size: [18.0, 12.0], rotation: 25.0, offset: [0.0, 0.0, 0.0],
                   scanner: {trajectory: mobile, ceiling: partial, crop_fraction: 0.5, range_noise: 0.008},
                   layout: {windows_per_metre: 0.0, columns: 2, wall_clutter_per_m: 0.3}}
    # no ceiling at all, few stations, 12 mm noise, open plan, a glass wall, dense furniture;
    train_no_ceiling: {seed: 105, storeys: 1, rooms: 6, size: [20.0, 12.0], rotation: -20.0, offset: [0.0, 0.0, 0.0],
                       scanner: {ceiling: none, area_per_station: 60.0, range_noise: 0.012},
                       layout: {open_plan: 0.4, glass_walls: 1, clutter_per_m2: 0.18}}
    # everything above 2.2 m cropped away (a mobile scan's export), sparse, furniture along the walls.
    train_cropped: {seed: 106, storeys: 1, rooms: 5, size: [16.0, 11.0], rotation: 40.0, offset: [0.0, 0.0, 0.0],
                    scanner: {crop_top: 2.2, angular_step: 1.0},
                    layout: {wall_clutter_per_m: 0.5, columns: 2}}

# Section 3.2: preprocessing.
subsample:
  cell: 0.05                  # Table 14 (1): grid subsampling distance

remove_noise:
  distance: 0.25              # Table 14 (2): connected-component distance
  min_points: 20000           # components at least this large are kept besides the largest
  min_fraction: 0.1           # and those at least this share of the largest (a room without floor and ceiling: its walls)

separate_levels:
  radius: 0.25                # Table 14 (3): neighbourhood for normals and verticality
  max_verticality: 0.1        # horizontal candidates: verticality = 1 - |n_z| below this
  segment_distance: 0.25      # connected components of horizontal candidates
  segment_step: 0.05          # largest height step between linked candidates (keeps slabs' two faces apart)
  min_segment_points: 5000    # paper: at least 5,000 points per horizontal segment
  min_storey_height: 2.0      # a storey reaches at least this from its floor to its highest ceiling (doors are 2.0-2.1 m)

# Section 3.3.1: semantic enrichment.
compute_features:
  radius: 0.25                # Table 14 (4)
  features: [planarity, verticality, normal_z, normal_change_rate]   # the paper's four
  # Ours on top (set to [] to reproduce the paper): how high and low the vertical surfaces in
  # the point's XY column reach, which tells furniture from the walls behind it, how high
  # the column itself reaches (lower under a door's or window's head: sills and jambs are wall),
  # and how high the vertical surfaces in line with the point's own reach. Also known:
  # height_above_floor, relative_height (they learn the training buildings' ceiling heights and
  # call a lower ceiling a wall), linearity, sphericity, omnivariance, eigenentropy, neighbour_count.
  extra_features: [column_top, column_bottom, column_cover, plane_top]
  column_cell: 0.125          # XY cell of the column features
  column_min_verticality: 0.8 # a point is on a vertical surface above this verticality
  # A column's floor is its lowest point within this many cells (a table hides the floor right
  # under it), its ceiling its highest point within this many (0: its own cell; across a thin
  # wall the next room's higher ceiling made a lower room's walls look short, like furniture).
  # Both 1: the column features as first written.
  column_floor_span_cells: 4
  column_ceiling_span_cells: 0
  column_cover_span_cells: 2  # column_cover: the column's top against the highest point within this many cells
  # A column whose highest point faces up (floor or desk, nothing seen above: a cropped ceiling)
  # takes the highest ceiling or wall top within this many cells (3 m) as its ceiling (0: its own top).
  column_open_span_cells: 24
  # plane_top: column_top along the point's own vertical surface, this far each way (metres). A
  # wall's face under a window stops at the sill, as a cabinet's front does, but beside the
  # window (up to 2 m wide) it runs on to the ceiling.
  plane_reach: 2.0

sample_training:
  datasets: [train_1, train_2, train_3, train_mobile, train_no_ceiling, train_cropped]
  per_class: 100000           # at most this many training rows per class and dataset

train_classifier:
  criterion: entropy
  max_depth: 10               # Table 14 (5)
  # Ours (1 reproduces the paper's tree, grown as deep as max_depth lets it): leaves of one or
  # two training rows are guesses, and the real S3DIS room put a fifth of its ceiling in one.
  min_samples_leaf: 100
  test_size: 0.2              # the paper's 80/20 split
  # Ours: a second tree, of only these datasets' samples (buildings scanned with their ceilings),
  # for the points under a seen ceiling (see classify_points); the first tree, of every dataset's,
  # classifies the rest. The column features mean something else where nothing was seen overhead,
  # and one tree of both kinds is worse at each. [] for one tree everywhere, as the paper.
  ceiling_datasets: [train_1, train_2, train_3]

# Table 6: naive Bayes and the SVM beside the tree, on its split (seed, test_size) and rows.
compare_classifiers:
  svm_max_train: 20000        # the Table 6 SVM trains on a stratified sample of this many rows (libsvm is quadratic)

# Which tree classifies a point, by the evidence overhead: the share of the plan cells within
# cover_radius of it whose highest point is a ceiling (a surface seen from below: oriented n_z
# at most ceiling_normal_z). At least min_ceiling_cover: the ceiling tree; less: the other.
classify_points:
  cover_cell: 0.25
  cover_radius: 3.0
  ceiling_normal_z: -0.9
  min_ceiling_cover: 0.5

# Section 3.3.2: space parsing and the adjacency graph.
parse_spaces:
  ceiling_wall_distance: 0.35 # Table 14 (6)
  dbscan_eps: 0.35            # Table 14 (7)
  dbscan_min_samples: 5       # DBSCAN core-point neighbour count
  min_points: 500             # clusters of at most this many ceiling points are dropped
  hole_gap: 1.5               # ceiling patches this close with no wall between are one space
  wall_min_verticality: 0.5   # only wall points this vertical cut the ceiling (0: all, as Algorithm 1)
  label_cell: 0.1             # labels spread from the ceiling patches on this grid, never across a wall (0: nearest patch, as Algorithm 1)
  barrier_min_points: 2       # a cell holding this many wall points is a wall
  barrier_close: 0.4          # gaps up to this wide in a wall's dotted line (far from the scanner) are closed
  nearest_radius: 1.0         # points this close to a ceiling patch take its space directly
  wall_min_neighbours: 3      # a wall point cuts the ceiling only amid this many (stray returns do not; 1: all)
  face_probe: 0.4             # a wall point takes the space its face fronts, looked up this far along its normal (0: nearest patch)
  face_depth: 1.0             # and only a space this deep in front of the face counts (rooms are; the ground outside a door is not)
  cover_cell: 0.25            # the ceiling's cover of a storey's scanned (non-wall) area is measured on this grid
  full_cover: 0.9             # a storey whose ceiling covers this much takes its spaces from the ceiling alone (Algorithm 1; the demo's cover 0.99)
  min_cover: 0.2              # below this the ceiling is ignored; between, rooms without ceiling come from the free space (a cropped or mobile scan)
  free_close: 0.3             # gaps up to this wide in the scanned free space (a far floor's rings) are closed
  door_radius: 0.55           # free space is cut into room cores at passages narrower than twice this (doors are 0.8-1.0 m)
  min_seed_area: 1.0          # free-space cores smaller than this (m2) are not rooms
  partition_gap: 1.6          # a glass partition: full-height posts (mullions) from a wall to a wall, each this near the next (0: none)
  post_size: 0.4              # a post is no larger than this in plan, with no wall this near across its line
  post_height: 0.8            # reaching over this fraction of the storey's wall height (furniture called wall does not)
  adjacency_distance: 1.0     # Table 14 (8)

# Section 3.4: geometry provision.
extract_footprints:
  grid_size: 0.25             # Table 14 (9): 0.25, 0.5 or 1
  min_cell_points: 3          # a grid cell with fewer points is empty
  close_gap: 0.25             # gaps between occupied cells up to this wide are closed (a far scan's rings)
  min_width: 1.2              # narrower parts of a footprint are cut off (doorways; rooms are wider)
  notch_support: 0.5          # a notch is kept only if walls bound this much of it (0: keep all, as the paper)
  max_clip: 0.6               # a footprint's edge moves in onto its wall's face from up to this far out (window and door reveals)
  max_extend: 2.5             # or out onto it from up to this far in (a long room's far end, where the ceiling thins out)
  face_cover: 0.3             # a face covers at least this fraction of the edge (one seen through a door does not)
  wall_band: 0.5              # only wall points this close to the ceiling mark faces and bound notches (furniture and doors stop lower)
  face_verticality: 0.2       # and only those on a vertical surface (1 - |nz|): far ceiling rings called wall are not faces
  face_bin: 0.02              # resolution of a face across its edge, metres
  face_step: 0.1              # and along it: its cover is counted in steps of this (an edge needs 7 to find one)

place_floorplan:
  xtol: 0.0001                # Table 8
  ftol: 0.0001
  max_iter: 50
  softness: 0.05              # soft margin of objective 9, so Nelder-Mead sees a slope
  sample_points: 5000         # points per space counted by objective 9
  max_wall_gap: 0.6           # facing edges at most this far apart are one wall's two faces
  min_overlap: 0.3            # and overlap by at least this
  snap_tolerance: 0.05        # edges closer than this lie on one line
  exterior_thickness: 0.3     # provisional, until fit_model measures the shared walls

fit_model:
  method: least_squares       # or nelder_mead, the paper's
  xtol: 0.0001                # Table 8
  ftol: 0.0001
  max_iter: 50
  # A wall seen from one side only (an exterior wall, from inside) shows its interior face; its
  # thickness, hence where its centre-line lies (half of it outward), comes from the first of:
  #   its own line's window and door reveals ("reveals"), else its outer face seen as a façade
  #   through another opening ("facade"); else the median of the building's walls measured so
  #   ("building_median"); else the assumption below ("assumed"). Each wall's model.json record,
  #   IFC (Orthobim_Provenance) and the fit report say which. The paper: the smallest shared wall.
  exterior_thickness: null    # a number forces every such wall to it ("params"); null: the chain above
  exterior_per_wall: true     # false: every exterior wall takes the building's median even where its own evidence differs
  assumed_exterior_thickness: 0.30  # no evidence anywhere in the building: a typical outer wall (null: the smallest shared wall, the paper's rule)
  max_thickness: 0.6          # the thickest wall looked for in reveals and façades
  min_exterior_thickness: 0.1 # an outer face nearer than this is a noisy scan's tail beyond the face or a board's edge (timber-framed outer walls are about 0.15)
  min_reveal_points: 150      # reveal points a line of exterior wall needs to be measured (fewer: a short piece whose points beyond are not reveals)
  reveal_cluster: 10          # the outer face is first the deepest reveal point with this many others within `noise` before it
  reveal_span: 0.08           # then the end of the reveals' last reveal_span before it (2 x their mean - its start: the range noise does not push it out)
  # a reveal's points: jambs are walls, but a window's head (seen from below) is often called ceiling, a sill's edge clutter
  reveal_classes: [wall, ceiling, clutter]
  facade_extent: 0.3          # façade points locate an outer face if they span this along the wall and in height
  noise: 0.02                 # the scan's range noise: reveals lie beyond it; the paper's Nelder-Mead loss is quadratic within it
  face_window: 0.05           # a face's own returns lie within this of it (its position is their median)
  face_reach: 0.3             # a face has points this near its wall's foot and top: where most points lie on a plane that does not reach down (glass in a window's recess), the densest that reaches both
  search: 0.45                # half-width of the band searched for a wall's face points
  end_margin: 0.3             # wall ends left out of the face fit (the perpendicular walls are there)
  min_face_points: 30         # a face needs this many points to count as seen
  slab_thickness: 0.25        # slabs are seen from one side only
  min_wall_length: 0.1        # shorter walls are slivers between two lines the fit merged
  min_thickness: 0.05         # a thinner fitted wall is two faces that are one; the plan's thickness is kept
  ceiling_below_walls: 0.1    # a space's ceiling points this far below its walls' top are cabinet tops and window heads, no ceiling: the walls' top is

# Doors and windows in the fitted walls (orthobim.openings): gaps empty on every face a wall shows
# a room (never its outside), bounded by the points inside the wall (jambs, head, sill).
detect_openings:
  classes: [wall, ceiling, clutter]  # the points that show faces and reveals (a head seen from below is often ceiling)
  cell: 0.05                  # the occupancy grid, along the wall and in height
  close_radius: 0.1           # occupied cells grown by this (the scan's sampling holes); edges corrected by it
  face_band: 0.06             # a face's points lie within this of the face (its returns, what stands against it)
  face_search: 0.15           # the face is looked for within this of the wall's fitted face (the fit may be off)
  face_reach: 0.3             # and reaches this near the wall's foot and top (glass in a window's recess does not; fit_model.face_reach)
  noise: 0.02                 # a reveal point lies more than this inside a face
  margin: 0.5                 # points this far beyond a one-faced wall's outer face are seen through its openings; and above its fitted top
  floor_clear: 0.05           # lower points are the floor's
  min_face_points: 30         # a face needs this many points to count as seen
  min_width: 0.5              # the narrowest opening
  max_width: 3.0              # the widest
  min_door_height: 1.6        # a gap from the floor this high is a door
  min_window_height: 0.5      # a window's gap is at least this high (a sparse scan's holes are smaller)
  min_sill: 0.2               # a gap starting this high is a window
  lintel: 0.1                 # the wall above a head is seen over at least this
  head_tolerance: 0.1         # one opening's columns agree on sill and head within this
  edge_search: 0.15           # reveal and face points are looked for within this of an edge's grid estimate
  min_reveal_points: 3        # an edge is taken from its reveal points if it has this many, else from the faces
  reveal_spread: 0.5          # a jamb's points span this share of the opening's height, a head's or sill's of its width
  min_window_head: 1.2        # a window's head is at least this high (a gap under a desk is none)
  min_evidence: 1             # edges seen inside the wall (jambs, head, sill; points seen through count as one)
  frame: 1.0                  # the wall beside an opening (outside the others) is looked at this far on each side
  min_frame_cover: 0.3        # and must be seen over this share of it: a gap in a seen wall, not in an unscanned one
  picture:                    # openings.png: each storey's plan with its openings, then the walls' elevations
    max_walls: 30             # elevations drawn at most: walls with openings first, then the longest
    columns: 5                # elevations per row
    max_points: 60000         # points drawn per panel at most
    dpi: 80                   # resolution (dots per inch)

# Every point's final class from the model (orthobim.labelling): the classifier sees 0.25 m around
# a point, the model sees the wall it lies on and the door whose leaf stands open.
label_points:
  face_band: 0.05             # a point inside a fitted wall or this near its face (m) ...
  face_angle: 25              # ... facing across it within this (degrees) is wall (0: off)
  face_fit: 2.0               # a point within this many of the wall's fit residuals (RMS) of its face ...
  face_lean: 60               # ... facing across it within this (degrees) is wall too (0: off)
  proud_fit: 4.0              # a point called wall out of a wall's face into a room by more than this many residuals, up to free_reach, is furniture (0: off)
  reveals: true               # a point called clutter inside a wall's box in one of its doors' or windows' openings (face_band beyond their edges) is wall
  leaf_band: 0.05             # an open door leaf's points lie this near its line through a hinge (m)
  leaf_angle: 20              # facing across that line, on a vertical surface, within this (degrees)
  min_leaf_span: 0.6          # spanning this fraction of the door's width and height (0: off)
  leaf_open: 15               # opened at least this from closed and from flat on the wall (degrees)
  free_reach: 0.15            # a point called wall farther than this from every fitted wall (m) ...
  tall_margin: 0.3            # ... whose plan cell's points stop this far below its room's ceiling (m) is furniture
  cut_margin: 0.1             # ... or this far, where no ceiling was seen and the room's top is its walls' (a cut scan)
  column_cell: 0.25           # that plan cell (m; 0: off)

# The IFC writer. Openings are filled by an IfcDoor (sill at the wall's base) or IfcWindow, each a
# thin box in the wall; every file is checked against ids/orthobim_model.ids (metrics/NAME/ids.json).
export_ifc:
  filling_depth: 0.05         # thickness of a door's or window's box (m): the scan gives its opening, not its leaf
  opening_overcut: 0.05       # an opening's box reaches this far beyond each wall face (m), so viewers cut clean
  type_step: 0.01             # a wall's type is its fitted thickness rounded to this (m), and it is written at it: a few types a modeller edits by, not one per fitted 0.1 mm (0: as fitted)
  on_ids_failure: fail        # a model that breaks the IDS stops the stage; warn: log it and go on
  picture:                    # model_3d.png: the written IFC as ifcopenshell triangulates it, a panel per storey
    elev: 35.0                # camera elevation above the horizon (degrees)
    azim: -60.0               # camera azimuth, counter-clockwise from the x axis (degrees)
    panel_size: [7.0, 4.5]    # one storey's panel, width and height (inches)
    dpi: 110                  # resolution (dots per inch)

# Section 5.1, Table 12: the comparison method of Wu et al. [32], run on our classifier's wall
# points and scored by `evaluate`'s rules (metrics/NAME/baseline.json beside metrics/NAME/model.json).
# Not the paper's values (it gives none for [32]): ours, for a 0.05 m subsampled scan.
baseline:
  distance_threshold: 0.02    # RANSAC: a point this close to a plane is its inlier
  ransac_n: 3                 # points per RANSAC hypothesis
  iterations: 500             # hypotheses per plane
  ransac_sample: 20000        # each plane is searched on a random sample of this many remaining points (a full storey: 10 s a plane)
  min_inliers: 150            # planes are taken out until one has fewer inliers than this
  max_planes: 300             # or this many per storey
  max_normal_z: 0.1           # a vertical plane (wall face): |n_z| of its unit normal at most this
  snap_angle_deg: 10.0        # and its normal within this of a building axis, onto which it is snapped
  normal_angle_deg: 45.0      # a plane's inliers with their own normal farther off than this are a crossing wall's, left out of its faces
  dbscan_eps: 0.35            # DBSCAN along the plane (position along it, height) splits it into faces
  dbscan_min_samples: 10
  min_instance_points: 150    # a face has at least this many points
  min_length: 0.3             # and is at least this long
  min_pair_distance: 0.05     # two parallel faces at least this far apart across (the thinnest wall)
  max_pair_distance: 0.6      # and at most this far (the thickest wall) are one wall's two sides
  min_overlap: 0.5            # if they overlap along the wall by this fraction of the shorter one
  default_thickness: 0.3      # a wall seen on one face only (fit_model's assumed_exterior_thickness)

# Section 4: evaluation against ground truth, where a dataset has it.
evaluate:
  buffers: [0.05, 0.10, 0.20] # wall matching buffers around the reference centre-lines
  match_angle_deg: 5.0        # a matched wall is parallel to its reference within this
  min_coverage: 0.0           # and covers at least this fraction of it (0: any piece inside the buffer)
  merge_angle_deg: 1.0        # collinear pieces of a wall are merged before matching, in both models
  merge_offset_fraction: 0.25 # within this fraction of the thinner wall's thickness across
  merge_gap: 0.02             # and this gap along
  room_iou: 0.5               # a reference room is found when a result space overlaps it with this IoU
  face_tolerance: 0.025       # an exterior wall's interior face is right within this of the reference's
  opening_centre: 0.10        # a door or window matches a reference one of its kind with its centre within this
  opening_width: 0.10         # and its width within this (in walls matched at the widest buffer)

# The report page of each dataset (data/NAME/report.html): it shows what the stages wrote, and has no knobs.
report: {}
