"""The paper's study: the four cases of the paper and the step-size guidance (`python -m study.paper_study`)."""
