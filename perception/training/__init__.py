"""Training the two networks (perception/models.py) in the thesis' three steps each, resumable.

    trainer.py        the staged, resumable loop both use, and the output folder's checks
    checkpoints.py    a step's checkpoint: write, resume, pass on
    schedules.py      the learning-rate schedules
    curves.py         the loss curves (curves.png)
    data.py           the split by motion, the frames in memory, the data's identity
    settings.py       what the two configs share
    cnn.py            ThesisCNN: its steps (cnn_config.py: TrainConfig), the "paste" augmentation (paste.py)
    convrnn.py        ConvRNN: its steps (convrnn_config.py: ConvRNNTrainConfig), its probe (probe.py)
"""
