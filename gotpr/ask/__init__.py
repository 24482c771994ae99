"""Asking back (issue 18): when a description fits several places, ask what tells them apart.

Layers, each importing only the ones above it in this list:

:mod:`~gotpr.ask.words`
    Everyday words for the map's tags: the kinds of place, settings and landmarks a
    question may name (never a tag name).
:mod:`~gotpr.ask.surroundings`
    A city's map features on a local plane, and what lies around any point.
:mod:`~gotpr.ask.questions`
    Yes/no questions made from what differs around the candidate places, each with a
    stable id and the chance that each candidate would answer yes.
:mod:`~gotpr.ask.choose`
    Soft answer likelihoods, the posterior over candidates and the questions of highest
    expected information gain.
:mod:`~gotpr.ask.said`
    What a description already said: the other words of a question's kind, the streets
    it puts the speaker on (questions that would only ask it again).
:mod:`~gotpr.ask.session`
    One round for :meth:`gotpr.locate.locator.Locator.locate`: re-rank by the given
    answers, then pick the next questions.
:mod:`~gotpr.ask.simulate`
    A simulated caller who answers from the map at the true spot, for evaluation.
"""
