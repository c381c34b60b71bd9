# Paper 4.4: talking heads decoded through the AAM (original = the fitted codes, proposed and
# phoneme-based = the BBF predictions), the frame strips of Figs. 4 and 5, the blinded study
# with its questionnaire page, the analysis of answers, and objective stand-ins.


wildcard_constraints:
    method="original|proposed|phoneme",


rule render_stimulus:
    input:
        model=f"{RESULTS}/aam/model.npz",
        codes=lambda wc: method_codes()[wc.method].format(clip=wc.clip),
        frames=f"{RESULTS}/frames/{{clip}}.npz",
    output:
        voice=report(
            f"{RESULTS}/stimuli/videos/{{clip}}_{{method}}_voice.mp4",
            caption="../report/stimulus.rst",
            category="6. Talking heads",
            subcategory="{clip}",
            labels={"clip": "{clip}", "method": "{method}"},
        ),
        silent=f"{RESULTS}/stimuli/videos/{{clip}}_{{method}}_silent.mp4",
    log:
        f"{LOGS}/render_stimulus/{{clip}}_{{method}}.log",
    benchmark:
        f"{BENCH}/render_stimulus/{{clip}}_{{method}}.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    script:
        "../scripts/render_stimulus.py"


rule frame_strips:
    input:
        model=f"{RESULTS}/aam/model.npz",
        frames=frames_of(TEST_CLIPS[: config["evaluate"]["n_strip_clips"]]),
        proposed=method_codes()["proposed"],
        phoneme=method_codes()["phoneme"],
    output:
        fig4=report(
            f"{RESULTS}/stimuli/fig4_every20.png",
            caption="../report/fig4.rst",
            category="6. Talking heads",
        ),
        fig5=report(
            f"{RESULTS}/stimuli/fig5_every5.png",
            caption="../report/fig5.rst",
            category="6. Talking heads",
        ),
    log:
        f"{LOGS}/frame_strips.log",
    benchmark:
        f"{BENCH}/frame_strips.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    script:
        "../scripts/frame_strips.py"


rule questionnaire:
    input:
        videos=expand(
            f"{RESULTS}/stimuli/videos/{{clip}}_{{method}}_{{track}}.mp4",
            clip=TEST_CLIPS,
            method=list(method_codes()),
            track=["voice", "silent"],
        ),
    output:
        study=directory(f"{RESULTS}/study"),
        key=f"{RESULTS}/study_key.json",
        screenshot=report(
            f"{RESULTS}/questionnaire/screenshot.png",
            caption="../report/questionnaire.rst",
            category="7. User study",
        ),
    log:
        f"{LOGS}/questionnaire.log",
    benchmark:
        f"{BENCH}/questionnaire.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        clips=TEST_CLIPS,
        seed=config["stimuli"]["seed"],
    script:
        "../scripts/questionnaire.py"


rule analyse_answers:
    input:
        study=f"{RESULTS}/study",
        key=f"{RESULTS}/study_key.json",
        answers=answer_files,
    output:
        results=f"{RESULTS}/questionnaire/results.json",
        problems=f"{RESULTS}/questionnaire/problems.tsv",
        fig6=report(
            f"{RESULTS}/questionnaire/fig6_emotion.png",
            caption="../report/fig6.rst",
            category="7. User study",
        ),
        fig7=report(
            f"{RESULTS}/questionnaire/fig7_compatibility.png",
            caption="../report/fig7.rst",
            category="7. User study",
        ),
        fig8=report(
            f"{RESULTS}/questionnaire/fig8_naturalness.png",
            caption="../report/fig8.rst",
            category="7. User study",
        ),
    log:
        f"{LOGS}/analyse_answers.log",
    benchmark:
        f"{BENCH}/analyse_answers.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        answers=config["questionnaire"]["answers"],
    script:
        "../scripts/analyse_answers.py"


rule objective:
    input:
        model=f"{RESULTS}/aam/model.npz",
        codes=expand(f"{RESULTS}/codes/{{clip}}.npz", clip=TRAIN_CLIPS + TEST_CLIPS),
        features=expand(f"{RESULTS}/features/acoustic/{{clip}}.npy", clip=TEST_CLIPS),
        proposed=method_codes()["proposed"],
        phoneme=method_codes()["phoneme"],
    output:
        report(
            f"{RESULTS}/questionnaire/objective.tsv",
            caption="../report/objective.rst",
            category="7. User study",
        ),
    log:
        f"{LOGS}/objective.log",
    benchmark:
        f"{BENCH}/objective.tsv"
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        split=SPLIT,
        fps=MEDIA["fps"],
    script:
        "../scripts/objective.py"
