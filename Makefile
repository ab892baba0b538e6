# The two commands: `make demo` (end-to-end demo on the shipped defaults) and `make test`.
# Both create the virtual environment and install the package on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Keep DDS traffic on this host.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: demo test venv bench clean urdf data data-extra data-rooms data-rooms2 data-rooms3 data-rooms4 data-rooms5 data-rooms6 data-rooms7 data-rooms8 data-rooms9 data-rooms10 data-rooms11 data-rooms12 data-rooms13 weights evaluate

$(STAMP): requirements.txt requirements-dev.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/affordance-predictor demo

test: $(STAMP)
	$(BIN)/python -m pytest -q test

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_fk.py
	$(BIN)/python benchmarks/bench_goal.py --data data/default

# The default dataset (5 people x 25 min, seed 0; about 20 s) and the shipped weights.
data: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/default --seed 0

# The shipped VRED (motion_vred.pt) was trained before its initial weights were seeded, so this
# target makes a different VRED (seed 3); every other shipped model is seeded and should come out
# bit for bit (motion_contact_gate.pt re-made and checked; place_surface.pt and
# place_surface_gaze.pt were trained by the same calls, train_place and train_heads, with two
# threads, and not re-made through make; grasp_object_gaze.pt is seeded too, but the object head
# shipped before it, trained again by its own call, came out different: the same losses for two
# epochs, then a drift to a best validation loss of 0.1148 against 0.1135; expect the same
# figures from this target, not always the same bytes). place_mlp_penalty_free_gaze.pt (the MDN
# that reads the gaze) was trained alone by the same train place call with `--variants
# mlp_penalty_free_gaze --threads 1`; the call below trains it among all the variants.
# place_surface_gaze.pt is the mean of two surface heads with gaze (`train heads --average`): the
# one of `--variants surface` and the one of `--variants surface_rank`, which also reads which
# candidate the gaze meets best; each trained by its call below with two threads.
SHIPPED = place_mlp_penalty_free place_mlp_penalty_free_gaze place_surface place_surface_gaze grasp_gaussian grasp_vmf grasp_object grasp_object_gaze motion_vred motion_contact motion_contact_gate motion_stance motion_path motion_path_plain
# Twenty more generated people (seed 1) for the gaze heads and the path, time-to-contact and stance
# models: none of them is a test person.
data-extra: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/extra --seed 1 --participants 20

# Sixteen procedural rooms (room seed 1), three people each (seed 100 + room): the affordance
# models train on the first eight (TRAIN_ROOMS_24 ...), the stance model on all sixteen, the
# time-to-contact and path models on these and every other generated room (MOTION_ROOMS), so
# that a room and a person they never saw look familiar (`train vred` trains VRED
# alone; `train motion` would train those three on the default room after it). The first eight
# are those of --rooms 8: a room depends on its index only. No test room or person is among them;
# room_08-15 stay out of the placeability and graspability models, for choosing them.
data-rooms: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms --rooms 16 --room-seed 1 --seed 100 --participants 3 --minutes 10

# Sixteen more training rooms, eight each of room seeds 2 and 3: with data/rooms room_00-07 the
# twenty-four rooms (TRAIN_ROOMS_24) of the MDNs and of the first surface head without gaze, which
# `train heads --variants surface_plain` trains (so `train place` leaves it out: --no-surface).
TRAIN_ROOMS_24 = data/rooms/room_0[0-7] data/rooms2/room_* data/rooms3/room_*
data-rooms2: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms2 --rooms 8 --room-seed 2 --seed 200 --participants 3 --minutes 10

data-rooms3: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms3 --rooms 8 --room-seed 3 --seed 300 --participants 3 --minutes 10

# Sixteen more rooms, eight each of room seeds 4 and 5 (people seeds 4000 and 5000: no test
# person's seed): forty rooms in all (TRAIN_ROOMS_40).
TRAIN_ROOMS_40 = $(TRAIN_ROOMS_24) data/rooms4/room_* data/rooms5/room_*
data-rooms4: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms4 --rooms 8 --room-seed 4 --seed 4000 --participants 3 --minutes 10

data-rooms5: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms5 --rooms 8 --room-seed 5 --seed 5000 --participants 3 --minutes 10

# Sixteen more rooms, eight each of room seeds 6 and 7 (people seeds 6000 and 7000): fifty-six
# rooms in all (TRAIN_ROOMS_56) for the surface and object heads with gaze.
TRAIN_ROOMS_56 = $(TRAIN_ROOMS_40) data/rooms6/room_* data/rooms7/room_*
# The 64 rooms of room seeds 1-7 (all sixteen of data/rooms, 192 people) for the time-to-contact
# and path models: room_08-15 of data/rooms choose the affordance models only.
MOTION_ROOMS = data/rooms/room_* data/rooms2/room_* data/rooms3/room_* data/rooms4/room_* data/rooms5/room_* data/rooms6/room_* data/rooms7/room_*
data-rooms6: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms6 --rooms 8 --room-seed 6 --seed 6000 --participants 3 --minutes 10

data-rooms7: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms7 --rooms 8 --room-seed 7 --seed 7000 --participants 3 --minutes 10

# Sixteen more rooms, eight each of room seeds 8 and 9 (people seeds 8000 and 9000): seventy-two
# rooms in all (TRAIN_ROOMS_72) for the grasp heads and the object head without gaze. They came
# after the time-to-contact models, which stay on the 64 rooms of MOTION_ROOMS.
TRAIN_ROOMS_72 = $(TRAIN_ROOMS_56) data/rooms8/room_* data/rooms9/room_*
# The shipped path models are means (`train path --average`): motion_path.pt of five, one of the
# 215 people of MOTION_ROOMS (and data/default, data/extra), one of 263 with the 48 of room seeds 8
# and 9 too (PATH_ROOMS), one of 311 with the 48 of room seeds 10 and 11 (PATH_ROOMS_311) and one
# of 359 with the 48 of room seeds 12 and 13 (PATH_ROOMS_359) and a second of the 359 with another
# seed (359s1); motion_path_plain.pt (for streams without gaze) of five too, the same recipe
# without gaze. Each reads the VRED that make weights trained (copied into its folder).
PATH_ROOMS = $(MOTION_ROOMS) data/rooms8/room_* data/rooms9/room_*
data-rooms8: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms8 --rooms 8 --room-seed 8 --seed 8000 --participants 3 --minutes 10

data-rooms9: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms9 --rooms 8 --room-seed 9 --seed 9000 --participants 3 --minutes 10

# Sixteen more rooms, eight each of room seeds 10 and 11 (people seeds 10000 and 11000), for the
# third path models (PATH_ROOMS_311): 311 people.
PATH_ROOMS_311 = $(PATH_ROOMS) data/rooms10/room_* data/rooms11/room_*
data-rooms10: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms10 --rooms 8 --room-seed 10 --seed 10000 --participants 3 --minutes 10

data-rooms11: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms11 --rooms 8 --room-seed 11 --seed 11000 --participants 3 --minutes 10

# Sixteen more rooms, eight each of room seeds 12 and 13 (people seeds 12000 and 13000), for the
# fourth members of the path models, with gaze and without (PATH_ROOMS_359): 359 people.
PATH_ROOMS_359 = $(PATH_ROOMS_311) data/rooms12/room_* data/rooms13/room_*
# The folders of the path members (each with a copy of the VRED it reads), named by their people.
PATH_MEMBERS = 215 263 311 359 359s1 plain215 plain263 plain311 plain359 plain359s1
data-rooms12: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms12 --rooms 8 --room-seed 12 --seed 12000 --participants 3 --minutes 10

data-rooms13: $(STAMP)
	$(BIN)/affordance-predictor simulate --out data/rooms13 --rooms 8 --room-seed 13 --seed 13000 --participants 3 --minutes 10

weights: data data-extra data-rooms data-rooms2 data-rooms3 data-rooms4 data-rooms5 data-rooms6 data-rooms7 data-rooms8 data-rooms9 data-rooms10 data-rooms11 data-rooms12 data-rooms13
	$(BIN)/affordance-predictor train grasp --data data/default --extra-data $(TRAIN_ROOMS_72) --out models
	$(BIN)/affordance-predictor train place --data data/default --extra-data $(TRAIN_ROOMS_24) --no-surface --out models
	$(BIN)/affordance-predictor train vred --data data/default --out models
	$(BIN)/affordance-predictor train contact --variants plain gate --data data/default --extra-data data/extra $(MOTION_ROOMS) --epochs 8 --threads 1 --out models
	$(BIN)/affordance-predictor train stance --data data/default --extra-data data/extra data/rooms/room_* --threads 1 --out models
	for m in $(PATH_MEMBERS); do mkdir -p models/path_members/$$m && cp models/motion_vred.pt models/path_members/$$m/; done
	$(BIN)/affordance-predictor train path --data data/default --extra-data data/extra $(MOTION_ROOMS) --epochs 24 --threads 1 --out models/path_members/215
	$(BIN)/affordance-predictor train path --data data/default --extra-data data/extra $(PATH_ROOMS) --epochs 24 --threads 1 --out models/path_members/263
	$(BIN)/affordance-predictor train path --data data/default --extra-data data/extra $(PATH_ROOMS_311) --epochs 24 --threads 1 --out models/path_members/311
	$(BIN)/affordance-predictor train path --data data/default --extra-data data/extra $(PATH_ROOMS_359) --epochs 24 --threads 1 --out models/path_members/359
	$(BIN)/affordance-predictor train path --data data/default --extra-data data/extra $(PATH_ROOMS_359) --epochs 24 --seed 1 --threads 1 --out models/path_members/359s1
	$(BIN)/affordance-predictor train path --average models/path_members/215/motion_path.pt models/path_members/263/motion_path.pt models/path_members/311/motion_path.pt models/path_members/359/motion_path.pt models/path_members/359s1/motion_path.pt --out models/motion_path.pt
	$(BIN)/affordance-predictor train path --variants plain --data data/default --extra-data data/extra $(MOTION_ROOMS) --epochs 24 --threads 1 --out models/path_members/plain215
	$(BIN)/affordance-predictor train path --variants plain --data data/default --extra-data data/extra $(PATH_ROOMS) --epochs 24 --threads 1 --out models/path_members/plain263
	$(BIN)/affordance-predictor train path --variants plain --data data/default --extra-data data/extra $(PATH_ROOMS_311) --epochs 24 --threads 1 --out models/path_members/plain311
	$(BIN)/affordance-predictor train path --variants plain --data data/default --extra-data data/extra $(PATH_ROOMS_359) --epochs 24 --threads 1 --out models/path_members/plain359
	$(BIN)/affordance-predictor train path --variants plain --data data/default --extra-data data/extra $(PATH_ROOMS_359) --epochs 24 --seed 1 --threads 1 --out models/path_members/plain359s1
	$(BIN)/affordance-predictor train path --average models/path_members/plain215/motion_path_plain.pt models/path_members/plain263/motion_path_plain.pt models/path_members/plain311/motion_path_plain.pt models/path_members/plain359/motion_path_plain.pt models/path_members/plain359s1/motion_path_plain.pt --out models/motion_path_plain.pt
	$(BIN)/affordance-predictor train heads --variants surface --data data/default --extra-data data/extra --rooms $(TRAIN_ROOMS_56) --out models/surface_members/cosine
	$(BIN)/affordance-predictor train heads --variants surface_rank --data data/default --extra-data data/extra --rooms $(TRAIN_ROOMS_56) --out models/surface_members/rank
	$(BIN)/affordance-predictor train heads --average models/surface_members/cosine/place_surface_gaze.pt models/surface_members/rank/place_surface_gaze.pt --out models/place_surface_gaze.pt
	$(BIN)/affordance-predictor train heads --variants surface_plain --data data/default --extra-data data/extra --rooms $(TRAIN_ROOMS_24) --out models/surface_members/plain24
	$(BIN)/affordance-predictor train heads --variants surface_plain --data data/default --extra-data data/extra --rooms $(TRAIN_ROOMS_56) --out models/surface_members/plain56
	$(BIN)/affordance-predictor train heads --average models/surface_members/plain24/place_surface.pt models/surface_members/plain56/place_surface.pt --out models/place_surface.pt
	$(BIN)/affordance-predictor train heads --variants object --data data/default --extra-data data/extra --rooms $(TRAIN_ROOMS_56) --out models
	mkdir -p affordance_predictor/resources/weights
	for m in $(SHIPPED); do cp models/$$m.pt affordance_predictor/resources/weights/; done

evaluate: $(STAMP)
	for w in place grasp motion; do $(BIN)/affordance-predictor evaluate $$w --data data/default --models models --out out/eval; done

urdf: $(STAMP)
	$(BIN)/python -m affordance_predictor.body.urdf affordance_predictor/resources/human.urdf

clean:
	rm -rf $(VENV) build install log out *.egg-info
