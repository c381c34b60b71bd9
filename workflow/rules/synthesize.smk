# Paper 2 (the synthesis part, Fig. 1) on anyone's speech: the trained model exported as a
# bundle the command line uses, and NAME.wav in the inputs folder turned into NAME.mp4.
ACOUSTIC_NETS = [n for n in NETWORKS if n.startswith("acoustic_") and "U" not in n]
CAUSAL_NETS = [n for n in NETWORKS if n.startswith("acoustic_") and "U" in n]
SYNTH_IN = config["synthesize"]["inputs"]


rule export_model:
    input:
        networks=expand(f"{RESULTS}/train/{{net}}.pt", net=ACOUSTIC_NETS),
        predictions=expand(f"{RESULTS}/predictions/{{net}}.npz", net=ACOUSTIC_NETS),
        causal=expand(f"{RESULTS}/train/{{net}}.pt", net=CAUSAL_NETS[:1]),
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=TRAIN_CLIPS + VAL_CLIPS),
        aam=f"{RESULTS}/aam/model.pkl",
    output:
        bundle=f"{RESULTS}/model/model.json",
        network=f"{RESULTS}/model/network.pt",
        aam=f"{RESULTS}/model/aam.pkl",
    log:
        f"{LOGS}/export_model.log",
    benchmark:
        f"{BENCH}/export_model.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        networks=ACOUSTIC_NETS,
        split=SPLIT,
        corpus=CORPUS["name"],
    script:
        "../scripts/export_model.py"


SYNTH_TARGETS = [f"{RESULTS}/model/model.json"]
